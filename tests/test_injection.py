"""Deck injection: a case value carrying a newline and a LIGGGHTS command is refused when the case
is loaded, before anything is rendered — for every string field of a case file and its tables."""

import shutil

import pytest

from packcli.case.loader import load_case
from packcli.errors import InputError

from conftest import PAPER_CASE

PAYLOADS = ["x\\nshell rm -rf /", "x\\ninclude /etc/passwd", "x\\nvariable a python evil", "x\\rshell ls"]

# (line in case.toml, its replacement with PAYLOAD standing for the injected string, the field named)
FIELDS = [
    ('id = "fe-amorphous-bimodal"', 'id = "PAYLOAD"', "case.id"),
    ('title = "Fe-Cr-Si-B-C', 'title = "PAYLOAD', "case.title"),
    ('name = "Fe72.2Cr2.2Si10.8B10.8C4', 'name = "PAYLOAD', "material.name"),
    ('description = "small powder', 'description = "PAYLOAD', "powders.S.description"),
    ('kind = "d-values"', 'kind = "PAYLOAD"', "powders.S.psd.kind"),
    ('basis = "volume"', 'basis = "PAYLOAD"', "powders.S.psd.basis"),
    ('components = ["S", "L"]', 'components = ["PAYLOAD", "L"]', "mixtures.components[0]"),
    ('basis = "mass"', 'basis = "PAYLOAD"', "mixtures.basis"),
    ('"5:3" = [5, 3]', '"PAYLOAD" = [5, 3]', "mixtures.ratios"),
    ('files = ["measurements.csv"]', 'files = ["PAYLOAD"]', "measurements.files[0]"),
    ('constants = "paper"', 'constants = "PAYLOAD"', "models.desmond.constants"),
    ('moments_table = "reference/table3_moments.csv"', 'moments_table = "PAYLOAD"', "models.desmond.moments_table"),
    ('source = "the paper, section 2.3, eq. (1)"', 'source = "PAYLOAD"', "models.desmond.constant_sets.paper.source"),
    ('file = "reference/table4_edem.csv"', 'file = "PAYLOAD"', "models.tables.edem.file"),
    ('description = "the paper\'s EDEM', 'description = "PAYLOAD', "models.tables.edem.description"),
    ('reference_mixture = "0:8"', 'reference_mixture = "PAYLOAD"', "magnetic.reference_mixture"),
    ('target_mixture = "5:3"', 'target_mixture = "PAYLOAD"', "magnetic.target_mixture"),
    ('youngs_modulus_pa = 5e6', 'youngs_modulus_pa = "PAYLOAD"', "dem.contact.youngs_modulus_pa"),
    ('container = "periodic"', 'container = "PAYLOAD"', "dem.fill.container"),
    ('orifice_diameter_mm = 2.5', 'orifice_diameter_mm = "PAYLOAD"', "experiments.repose.orifice_diameter_mm"),
]


def _inject(tmp_path, old, new):
    case = tmp_path / "case"
    shutil.copytree(PAPER_CASE, case, ignore=shutil.ignore_patterns("results"))
    text = (case / "case.toml").read_text()
    assert old in text, old
    line_start = text.index(old)
    (case / "case.toml").write_text(text[:line_start] + new + text[line_start + len(old):])
    return case


def test_every_string_field_is_covered():
    import tomllib

    raw = tomllib.loads((PAPER_CASE / "case.toml").read_text())

    def strings(d, prefix=""):
        for k, v in d.items():
            p = f"{prefix}.{k}" if prefix else k
            if isinstance(v, dict):
                yield from strings(v, p)
            elif isinstance(v, str):
                yield p
            elif isinstance(v, list) and any(isinstance(x, str) for x in v):
                yield p + "[0]"

    covered = {f for _, _, f in FIELDS}
    missing = [p for p in strings(raw) if p not in covered and not p.startswith("powders.L")
               and not p.startswith("models.desmond.constant_sets.dw2014") and not p.startswith("models.tables.desmond")]
    assert missing == []


@pytest.mark.parametrize("old, new, field", FIELDS, ids=[f for _, _, f in FIELDS])
@pytest.mark.parametrize("payload", PAYLOADS)
def test_injected_string_is_refused_at_load(tmp_path, old, new, field, payload):
    case = _inject(tmp_path, old, new.replace("PAYLOAD", payload))
    with pytest.raises(InputError) as e:
        load_case(case)
    msg = str(e.value)
    assert field.split("[")[0].split(".")[0] in msg
    assert "\n" not in msg and "\r" not in msg  # the error itself stays one line


@pytest.mark.parametrize("column, row", [
    ("mixture", "5:3\\nshell ls,tap_pf,0.7,,x"),
    ("source", '5:3,tap_pf,0.7,,"Table 2\nshell rm -rf /"'),
    ("observable", "5:3,tap_pf;shell,0.7,,x"),
])
def test_injection_in_a_measurement_file(tmp_path, column, row):
    case = tmp_path / "case"
    shutil.copytree(PAPER_CASE, case, ignore=shutil.ignore_patterns("results"))
    (case / "bad.csv").write_text("mixture,observable,value,uncertainty,source\n" + row + "\n")
    with pytest.raises(InputError, match="bad.csv"):
        load_case(case, [case / "bad.csv"])

"""Property-based tests (hypothesis): whatever a user puts in a case or a dump, packcli either
loads valid values or gives its own clean error — never another exception."""

import math
import shutil

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from packcli.case.loader import load_case
from packcli.errors import InputError, ReadError
from packcli.io.liggghts_dump import read_dump

from conftest import DATA

BASE = (DATA / "mini_case" / "case.toml").read_text()

toml_values = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(lambda x: "nan" if x != x else ("inf" if x == math.inf else
                                                                                       ("-inf" if x == -math.inf else repr(x)))),
    st.integers(-10**6, 10**6).map(str),
    st.text(max_size=12).map(lambda s: '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'),
    st.booleans().map(lambda b: "true" if b else "false"),
    st.lists(st.integers(-3, 3), max_size=4).map(lambda xs: "[" + ", ".join(map(str, xs)) + "]"),
)

SLOTS = ["true_density_g_cm3 = 2.5", "median_um = 10.0", "sigma = 0.3", '"mix" = [1, 1]', "bulk_pf = 0.01",
         'id = "mini"', 'basis = "volume"']


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(slot=st.sampled_from(SLOTS), value=toml_values)
def test_case_loader_loads_or_says_why(tmp_path_factory, slot, value):
    d = tmp_path_factory.mktemp("c")
    for f in ("coarse_psd.csv", "measurements.csv"):
        shutil.copy(DATA / "mini_case" / f, d / f)
    key = slot.split(" = ")[0]
    (d / "case.toml").write_text(BASE.replace(slot, f"{key} = {value}", 1))
    try:
        case = load_case(d)
    except InputError as e:
        assert "\n" not in str(e)
        return
    # what loads is valid
    assert case.true_density > 0
    for m in case.mixtures.values():
        assert abs(sum(m.mass_fractions.values()) - 1) < 1e-9 and min(m.mass_fractions.values()) >= 0
    for p in case.powders.values():
        assert p.psd.number_moment(1) > 0


HEADER = "ITEM: TIMESTEP\n1\nITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS ff ff ff\n0 1\n0 1\n0 1\nITEM: ATOMS id type x y z radius\n"


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(n=st.integers(0, 5), body=st.text(alphabet="0123456789 .-e\nxITEM:", max_size=200))
def test_dump_reader_reads_or_says_why(tmp_path_factory, n, body):
    p = tmp_path_factory.mktemp("d") / "x.dump"
    p.write_text(HEADER.format(n=n) + body)
    try:
        frames = read_dump(p)
    except ReadError:
        return
    for f in frames:
        assert f.data.shape[1] == len(f.columns)
        assert (f.data == f.data).all()  # no NaN gets through


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(raw=st.binary(max_size=300))
def test_dump_reader_on_arbitrary_bytes(tmp_path_factory, raw):
    p = tmp_path_factory.mktemp("b") / "x.dump"
    p.write_bytes(raw)
    try:
        read_dump(p)
    except ReadError:
        pass


SIZES = (DATA / "mini_case" / "case.toml").read_text().replace(
    'kind = "table"\nbasis = "volume"\nfile = "coarse_psd.csv"', 'kind = "monodisperse"\ndiameter_um = {coarse}').replace(
    "median_um = 10.0", "median_um = {fine}").replace("sigma = 0.3", "sigma = {sigma}") + \
    "\n[dem]\nsize_scale = {scale}\n"


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(fine=st.floats(-3.0, 5.0), coarse=st.floats(-3.0, 5.0), sigma=st.sampled_from([1e-9, 1e-3, 0.3, 1.5, 3.0]),
       scale=st.sampled_from([1e-3, 1.0, 10.0, 1e4]), experiment=st.sampled_from(["fill", "tap", "repose"]))
def test_tiny_sizes_and_huge_size_ratios_render_compare_or_say_why(tmp_path_factory, fine, coarse, sigma, scale,
                                                                   experiment):
    """Diameters from 1 nm to 100 mm, size ratios up to 1e8, widths from none to the limit: every
    model and every deck either gives finite numbers or a clean error."""
    from packcli.compare import compare
    from packcli.dem.render import render
    from packcli.dem.setup import build_setup
    from packcli.models.registry import parse_model

    d = tmp_path_factory.mktemp("s")
    shutil.copy(DATA / "mini_case" / "measurements.csv", d / "measurements.csv")
    (d / "case.toml").write_text(SIZES.format(fine=repr(10**fine), coarse=repr(10**coarse), sigma=sigma, scale=scale))
    try:
        case = load_case(d)
    except InputError:
        return
    for spec in ("lpm:observable=bulk_pf", "cpm:observable=bulk_pf", "lpm:classes=6,pure=spheres,observable=bulk_pf",
                 "cpm:classes=8,observable=bulk_pf"):
        try:
            c = compare(case, [parse_model(spec)])
        except InputError:
            continue
        pred = c.points.predicted.dropna()
        assert ((pred > 0) & (pred < 1)).all(), spec
    try:
        setup = build_setup(case, "mix", experiment, resolution="quick")
    except InputError:
        return
    assert math.isfinite(setup.dt) and setup.dt > 0 and setup.estimated_particles >= 1
    render(setup, "3.8.0")

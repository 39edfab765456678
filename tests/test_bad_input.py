"""The bad-input corpus: each file says on its first line what the one-line error must contain.
Every one must exit 2 with a single line naming the file and the field, no traceback, and
write nothing."""

from pathlib import Path

import pytest

from packcli.cli import main

from conftest import DATA

BAD_CASES = sorted((DATA / "bad_cases").glob("*.toml"))
BAD_MEASUREMENTS = sorted((DATA / "bad_measurements").glob("*.csv"))


def _expect(path: Path) -> str:
    first = path.read_text().splitlines()[0]
    assert first.startswith("# expect: "), path
    return first[len("# expect: "):]


def _assert_clean_error(res, expect, name_in_message, out_dir):
    assert res.exit_code == 2, (res.output, res.stderr)
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("error: ")
    assert name_in_message in lines[0], lines[0]
    assert expect in lines[0], lines[0]
    assert "Traceback" not in res.stderr + res.output
    assert not out_dir.exists()


def test_corpus_is_large_enough():
    assert len(BAD_CASES) >= 12 and len(BAD_MEASUREMENTS) >= 12


@pytest.mark.parametrize("path", BAD_CASES, ids=lambda p: p.stem)
def test_bad_case_file(runner, tmp_path, path):
    out = tmp_path / "out"
    res = runner.invoke(main, ["compare", str(path), "--model", "desmond", "-o", str(out)])
    expect = _expect(path)
    # the error names the file that is wrong: the case file, or the table it points to
    named = expect.split(":")[0] if expect.split(":")[0].endswith(".csv") else path.name
    _assert_clean_error(res, expect, named, out)


@pytest.mark.parametrize("path", BAD_MEASUREMENTS, ids=lambda p: p.stem)
def test_bad_measurement_file(runner, tmp_path, path):
    out = tmp_path / "out"
    res = runner.invoke(main, ["compare", str(DATA / "mini_case"), "--measurements", str(path),
                               "--model", "desmond", "-o", str(out)])
    _assert_clean_error(res, _expect(path), path.name, out)

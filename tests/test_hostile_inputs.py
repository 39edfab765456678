"""Inputs that hang, eat memory or point outside the case: FIFOs, devices, files over the cap,
symlinks out of the case folder. Each is one line naming the file, exit status 2, and nothing
written. The commands run as subprocesses with a timeout, so a regression that hangs fails here
instead of stopping the suite."""

import os
import shutil
import subprocess
import sys

import pytest

from conftest import DATA, DEM_CASE, PAPER_CASE, one_line_error


def packcli(*args, timeout=60):
    res = subprocess.run([sys.executable, "-m", "packcli.cli", *map(str, args)], capture_output=True, text=True,
                         timeout=timeout)
    return res


def one_line(res, code=2):
    return one_line_error(res.returncode, res.stderr, code)


@pytest.fixture
def mini(tmp_path):
    dst = tmp_path / "case"
    shutil.copytree(DATA / "mini_case", dst)
    return dst


def test_fifo_as_measurements(tmp_path):
    fifo = tmp_path / "m.csv"
    os.mkfifo(fifo)
    line = one_line(packcli("compare", PAPER_CASE, "--measurements", fifo, "--model", "desmond", "-o", tmp_path / "o"))
    assert f"{fifo}: is a FIFO, not a regular file" in line
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("device, kind", [("/dev/zero", "a device"), ("/dev/urandom", "a device"),
                                          ("/proc/self", "a directory")])
def test_devices_as_measurements(tmp_path, device, kind):
    line = one_line(packcli("compare", PAPER_CASE, "--measurements", device, "--model", "desmond", "-o",
                            tmp_path / "o"))
    assert f"is {kind}" in line


def test_a_file_over_the_cap(tmp_path):
    big = tmp_path / "big.csv"
    with open(big, "w") as fh:
        fh.write("mixture,observable,value\n")
        fh.write("8:0,tap_pf,0.7\n" * (18 << 16))  # 17.7 MB: more than the 16 MiB a table may be
    line = one_line(packcli("compare", PAPER_CASE, "--measurements", big, "--model", "desmond", "-o", tmp_path / "o"))
    assert "is larger than 16 MiB" in line


def test_fifo_as_case_file(tmp_path):
    case = tmp_path / "case"
    case.mkdir()
    os.mkfifo(case / "case.toml")
    line = one_line(packcli("check", case))
    assert "case.toml: is a FIFO" in line


@pytest.mark.parametrize("name", ["coarse_psd.csv", "measurements.csv"])
def test_fifo_as_a_table_the_case_names(mini, name):
    (mini / name).unlink()
    os.mkfifo(mini / name)
    line = one_line(packcli("check", mini))
    assert f"{name}: is a FIFO" in line


def test_fifo_as_moments_table(mini):
    os.mkfifo(mini / "moments.csv")
    with open(mini / "case.toml", "a") as fh:
        fh.write('\n[models.desmond]\nmoments_table = "moments.csv"\n[models.desmond.constant_sets.p]\n'
                 "phi_star = 0.64\nc1 = 1.0\nc2 = 1.0\ndelta_max = 1.0\n")
    line = one_line(packcli("check", mini))
    assert "moments.csv: is a FIFO" in line


def test_fifo_and_directory_as_model_file(tmp_path):
    case = tmp_path / "case"
    shutil.copytree(DEM_CASE, case)
    (case / "models").mkdir()
    os.mkfifo(case / "models" / "hang.toml")
    (case / "models" / "dir.toml").mkdir()
    (case / "models" / "latin.toml").write_bytes('[model]\ndescription = "coh\xe9sion"\n'.encode("latin-1"))
    for name, expect in (("hang", "hang.toml: is a FIFO"), ("dir", "dir.toml: is a directory"),
                         ("latin", "latin.toml: is not UTF-8 text")):
        line = one_line(packcli("sweep", case, "--model", name, "--experiments", "fill", "--mixtures", "1:0"))
        assert expect in line, line
    assert not (case / "results").exists()


def test_symlinks_that_leave_the_case_are_not_followed(mini, tmp_path):
    secret = tmp_path / "secret.csv"
    secret.write_text("SECRET-TOKEN-123,cumulative\n1,0\n2,1\n")
    (mini / "coarse_psd.csv").unlink()
    (mini / "coarse_psd.csv").symlink_to(secret)
    res = packcli("check", mini)
    line = one_line(res)
    assert "powders.C.psd.file: 'coarse_psd.csv': is a symlink that leads out of the case folder" in line
    assert "SECRET" not in res.stderr + res.stdout
    # a symlink inside the case folder is an ordinary file of the case
    (mini / "tables").mkdir()
    shutil.copy(DATA / "mini_case" / "coarse_psd.csv", mini / "tables" / "coarse.csv")
    (mini / "coarse_psd.csv").unlink()
    (mini / "coarse_psd.csv").symlink_to("tables/coarse.csv")
    res = packcli("check", mini)
    assert res.returncode == 0, res.stderr


def test_an_error_quotes_a_short_escaped_excerpt_only(mini):
    long_header = "mixture,observable,value," + "x" * 300 + "\x1b[31m"
    (mini / "measurements.csv").write_text(long_header + "\nF,bulk_pf,0.6,1\n")
    line = one_line(packcli("check", mini))
    assert "unknown column 'xxxxxxxxxxxxxxxxxxxx" in line and "...'" in line
    assert "x" * 41 not in line and "\x1b" not in line


def test_a_byte_order_mark_is_accepted_everywhere(mini):
    # what Excel and many Windows tools write at the start of a text file
    for name in ("case.toml", "measurements.csv", "coarse_psd.csv"):
        p = mini / name
        p.write_bytes(b"\xef\xbb\xbf" + p.read_bytes())
    with open(mini / "measurements.csv", "rb") as fh:
        raw = fh.read()
    (mini / "measurements.csv").write_bytes(raw[:3] + b"# a comment first, as instruments write\n" + raw[3:])
    res = packcli("check", mini, "--json")
    assert res.returncode == 0, res.stderr
    import json

    info = json.loads(res.stdout)
    assert info["case"] == "mini" and info["measurements"] > 0

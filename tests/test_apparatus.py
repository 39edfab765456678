"""One apparatus per case: every mixture meets the same container, funnel and plate (lengths in
the case's largest D50), stated in meta.json and printed with every run."""

import dataclasses
import json

import pytest
from conftest import DEM_CASE, PAPER_CASE, render_paper_run

from packcli.case.loader import load_case
from packcli.dem.setup import apparatus_length, build_setup
from packcli.effects import EFFECTS

BED = ("container_diameter_m", "bed_height_m", "half_side_m", "container")
FUNNEL = ("orifice_diameter_m", "plate_diameter_m", "tip_z_m", "funnel_top_z_m", "funnel_top_radius_m",
          "cone_half_angle_deg")


def geometry(case, mixture, experiment, keys, settings=None, resolution="quick"):
    g = build_setup(case, mixture, experiment, resolution=resolution, settings=settings).geometry
    return {k: g[k] for k in keys}


@pytest.mark.parametrize("resolution", ["quick", "default", "fine"])
def test_every_mixture_of_the_paper_case_meets_one_apparatus(resolution):
    case = load_case(PAPER_CASE)
    big = dataclasses.replace(case.dem, max_particles=5_000_000)  # fine: the S bed is ~1e5 spheres
    for experiment, keys in (("fill", BED), ("tap", BED)):
        shapes = [geometry(case, m, experiment, keys, settings=big, resolution=resolution) for m in case.mixtures]
        assert all(s == shapes[0] for s in shapes), experiment
    # the funnel and its plate: the same numbers and the same STL bytes for both powders
    s80 = build_setup(case, "8:0", "repose", resolution=resolution, settings=big)
    s08 = build_setup(case, "0:8", "repose", resolution=resolution, settings=big)
    assert {k: s80.geometry[k] for k in FUNNEL} == {k: s08.geometry[k] for k in FUNNEL}
    from packcli.dem.experiments import experiment

    assert experiment("repose").meshes(s80) == experiment("repose").meshes(s08)


def test_the_apparatus_is_the_case_s_largest_particle():
    case = load_case(PAPER_CASE)
    s = case.dem
    L = case.powders["L"].fit.d_values[0.5] * 1e-6 * s.size_scale  # one class per powder: L's D50
    assert apparatus_length(case) == pytest.approx(L)
    g = build_setup(case, "8:0", "tap", resolution="quick").geometry
    assert g["container_diameter_m"] == pytest.approx(4.0 * L)  # quick: 4 case diameters
    assert g["apparatus"] == "case"
    # the S bed is as many L diameters wide as the L bed: about 3.9x as many S diameters
    st = build_setup(case, "8:0", "tap", resolution="quick")
    assert g["container_diameter_m"] / st.d_max == pytest.approx(4.0 * 74.69 / 18.92, rel=1e-6)


def test_an_effect_that_resolves_more_classes_keeps_the_apparatus():
    case = load_case(PAPER_CASE)
    wide = EFFECTS["psd_width"].apply(case.dem, {"classes_per_powder": 3})
    for m in ("8:0", "5:3", "0:8"):
        assert geometry(case, m, "tap", BED, settings=wide) == geometry(case, m, "tap", BED)


def test_per_mixture_sizing_is_a_stated_choice():
    case = load_case(DEM_CASE)  # apparatus = "mixture" (to keep the suite short)
    assert case.dem.apparatus == "mixture"
    own = [geometry(case, m, "fill", BED) for m in ("1:0", "0:1")]
    assert own[0] != own[1]
    one = dataclasses.replace(case.dem, apparatus="case")
    shared = [geometry(case, m, "fill", BED, settings=one) for m in ("1:0", "0:1")]
    assert shared[0] == shared[1] == own[1]  # L is the case's largest particle


def test_meta_and_output_state_the_apparatus(tmp_path, runner):
    output, meta = render_paper_run(runner, tmp_path / "r", "repose", "8:0")
    assert "apparatus: one for every mixture of the case" in output
    assert "746.9 um" in output  # L's D50 74.69 um x size_scale 10
    assert meta["geometry"]["apparatus"] == "case"
    assert meta["geometry"]["apparatus_length_m"] == pytest.approx(74.69e-5)


@pytest.mark.liggghts
def test_fine_and_coarse_beds_in_one_container(dem_runs):
    """Real runs: the S bed and the L bed of the test case in the same cylinder. The same bed
    volume holds (d_L/d_S)^3 = 6.6 times as many S spheres, give or take the two packings."""
    _, fine = dem_runs("fill", "1:0", apparatus="case")
    _, coarse = dem_runs("fill", "0:1", apparatus="case")
    assert fine.ok and coarse.ok, (fine.message, coarse.message)
    mf, mc = (json.loads((dem_runs.base / st.run_id / "meta.json").read_text()) for st in (fine, coarse))
    assert mf["geometry"]["container_diameter_m"] == mc["geometry"]["container_diameter_m"]
    for st in (fine, coarse):
        assert 0.5 < st.result["bulk_pf"] < 0.72
    ratio = fine.result["particles"] / coarse.result["particles"]
    volume_ratio = (75.0 / 40.0) ** 3 * fine.result["bed_height_m"] / coarse.result["bed_height_m"]
    assert ratio == pytest.approx(volume_ratio * fine.result["bulk_pf"] / coarse.result["bulk_pf"], rel=0.25)
    # a bed 11 S diameters wide packs denser than one 6 L diameters wide (the wall's share)
    assert fine.result["bulk_pf"] > coarse.result["bulk_pf"]

"""A bed must hold the mixture it was asked for: LIGGGHTS' insert/pack can place the coarse
spheres and none of a fine class, and such a bed is no measurement of the mixture."""

import numpy as np
import pytest

from packcli.analysis.checks import Unphysical
from packcli.dem.experiments.fill import check_mixture

# the paper case's 1:7 mixture at one class per powder (the simulated D50s)
META = {"classes": [
    {"powder": "S", "atom_type": 1, "diameter_m": 1.892e-4, "mass_fraction": 0.125, "atom_radius_m": 9.46e-5},
    {"powder": "L", "atom_type": 2, "diameter_m": 7.469e-4, "mass_fraction": 0.875, "atom_radius_m": 3.7345e-4}]}


def _radii(n_fine, n_coarse):
    return np.r_[np.full(n_fine, 9.46e-5), np.full(n_coarse, 3.7345e-4)]


def test_a_bed_in_the_asked_proportions_passes():
    # 0.125 / 0.875 by volume: (0.7469 / 0.1892)^3 = 61.5 fines per coarse sphere x 1/7
    share = check_mixture(_radii(502, 57), META, "fill.dump")
    assert share == pytest.approx([0.125, 0.875], abs=0.005)


def test_a_bed_without_its_fines_is_unphysical():
    # what a 1:7 run in a cell four coarse diameters wide held (57 coarse spheres, no fine one)
    with pytest.raises(Unphysical, match=r"holds 0\.0 % S .* asks for 12\.5 %"):
        check_mixture(_radii(0, 57), META, "fill.dump")


def test_few_coarse_particles_are_allowed_their_graininess():
    # a 7:1 bed with 9 coarse spheres: one sphere more or less is 1.4 % of the volume
    meta = {"classes": [dict(META["classes"][0], mass_fraction=0.875), dict(META["classes"][1], mass_fraction=0.125)]}
    check_mixture(_radii(3858, 10), meta, "fill.dump")  # 9 asked for, 10 placed: within two particles

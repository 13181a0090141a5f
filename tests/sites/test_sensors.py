"""Sensor presets: metres to cells, validation, and what a 360-degree model's heading changes (nothing)."""

import numpy as np
import pytest

from jaxlidar.reference.visibility import visible_mask
from jaxlidar.sites import sensors
from jaxlidar.sites.sensors import PRESETS, SensorModel
from jaxlidar.visibility import SensorConfig


def test_the_issue_s_seven_presets_with_their_datasheet_fields():
    assert list(PRESETS) == [
        "livox-mid70",
        "livox-mid40",
        "livox-avia",
        "vlp16",
        "ouster-os1",
        "sick-tim571",
        "hokuyo-utm30lx",
    ]
    assert {m.name: m.fov_deg for m in PRESETS.values()} == {
        "livox-mid70": 70.4,
        "livox-mid40": 38.4,
        "livox-avia": 70.4,
        "vlp16": 360.0,
        "ouster-os1": 360.0,
        "sick-tim571": 270.0,
        "hokuyo-utm30lx": 270.0,
    }
    assert PRESETS["sick-tim571"].max_range_m == 25.0 and PRESETS["hokuyo-utm30lx"].max_range_m == 30.0
    assert all(m.source for m in PRESETS.values())
    assert [m.rotates for m in PRESETS.values()] == [True, True, True, False, False, True, True]


def test_metres_become_cells_of_the_site_resolution():
    cfg = sensors.preset("livox-mid70").config(0.05)
    assert cfg == SensorConfig(n_dirs=24, fov_deg=70.4, max_range=1800.0, min_range=1.0)
    cfg = sensors.preset("sick-tim571").config(0.10, n_dirs=8)
    assert (cfg.n_dirs, cfg.max_range, cfg.min_range) == (8, 250.0, 0.5)
    assert SensorModel("x", "X", 90.0, None).config(0.1).max_range is None


def test_a_blind_zone_of_one_cell_hides_only_the_own_cell():
    grid = np.zeros((5, 5), bool)
    cfg = sensors.preset("livox-mid70").config(0.05)  # 0.05 m blind zone = 1 cell at 5 cm
    seen = visible_mask(grid, (2, 2, 0), cfg.n_dirs, cfg.fov_deg, cfg.max_range, None, cfg.min_range)
    paper = visible_mask(grid, (2, 2, 0), 24, 70.4)
    assert paper[2, 2] and not seen[2, 2]
    paper[2, 2] = False
    np.testing.assert_array_equal(seen, paper)


def test_a_360_degree_model_sees_the_same_from_every_heading(rng):
    grid = rng.random((6, 6)) < 0.2
    grid[3, 3] = False
    cfg = sensors.preset("vlp16").config(0.5, n_dirs=6)  # 1 m = 2 cells blind, 100 m range
    masks = [
        visible_mask(grid, (3, 3, d), cfg.n_dirs, cfg.fov_deg, cfg.max_range, None, cfg.min_range) for d in range(6)
    ]
    assert all((m == masks[0]).all() for m in masks) and not masks[0][2:5, 2:5].any()


def test_bad_models_and_names_are_refused():
    with pytest.raises(ValueError, match="unknown sensor 'mid70'; presets: livox-mid70, livox-mid40"):
        sensors.preset("mid70")
    with pytest.raises(ValueError, match="fov_deg must be in"):
        SensorModel("x", "X", 0.0, 10.0)
    with pytest.raises(ValueError, match="min_range_m must be < max_range_m"):
        SensorModel("x", "X", 90.0, 1.0, 2.0)
    with pytest.raises(ValueError, match="name must be a non-empty word"):
        SensorModel("a b", "X", 90.0, 1.0)
    with pytest.raises(ValueError, match="resolution must be in"):
        sensors.preset("vlp16").config(0.0)
    assert sensors.describe_presets().splitlines()[3].startswith("vlp16")

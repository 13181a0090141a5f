"""A site problem from a map file, sensor names and rules in metres (jaxlidar.sites.assemble):
hand-worked cells and headings, the same problem as jaxlidar place's flags, and bad input."""

import numpy as np
import pytest

from jaxlidar import sites
from jaxlidar.cli.commands import place_problem
from jaxlidar.sites import assemble
from jaxlidar.sites.site_map import FREE, OCCUPIED, MapFrame, Site, save_ros_map


@pytest.fixture
def hall(tmp_path):
    """A 4 m x 2 m hall at 0.25 m (16 x 8 cells, rows up) walled round, origin (1, 2) m, one pillar
    cell at row 3, column 8: its map_server YAML."""
    cells = np.full((8, 16), FREE, np.uint8)
    cells[[0, -1], :] = OCCUPIED
    cells[:, [0, -1]] = OCCUPIED
    cells[3, 8] = OCCUPIED
    path = tmp_path / "hall.yaml"
    save_ros_map(path, Site(cells, MapFrame(0.25, (1.0, 2.0, 0.0))))
    return path


def test_metres_and_degrees_become_the_cells_and_headings_worked_by_hand(hall):
    problem = sites.site_problem(
        hall, ["vlp16:2", ("livox-mid70", 1)], mount="near-walls:0.25", min_spacing=1.0, n_dirs=8,
        fixed=[("vlp16", 1.0 + 0.25 * 2.5, 2.0 + 0.25 * 1.5, 91.0)],
    )  # fmt: skip
    # the point (1.625, 2.375) m is the centre of column 2, row 1; 91 degrees is nearest heading 2 of 8 (90)
    assert [f.pose for f in problem.fixed] == [(1, 2, 2)] and problem.fixed[0].model.name == "vlp16"
    assert problem.min_spacing == pytest.approx(4.0)  # 1 m of 0.25 m cells
    assert [(m.name, n) for m, n in problem.sensors] == [("vlp16", 2), ("livox-mid70", 1)]
    # within 0.25 m (one cell) of a wall: the ring of cells inside the walls and the pillar's 4 neighbours
    grid = problem.grid
    expected = np.zeros_like(grid)
    expected[[1, -2], 1:-1] = True
    expected[1:-1, [1, -2]] = True
    expected[[2, 4, 3, 3], [8, 8, 7, 9]] = True
    expected[1, 2] = False  # the pre-placed sensor's cell is taken
    np.testing.assert_array_equal(problem.mount, expected & ~grid)


def test_the_library_call_is_the_problem_jaxlidar_place_solves(hall, tmp_path):
    painted = np.full((8, 16, 3), 255, np.uint8)
    painted[4:6, 2:6] = 0  # dark pixels: image rows run down, so cells (2..3, 2..5)
    from PIL import Image

    Image.fromarray(painted).save(tmp_path / "target.png")
    kwargs = dict(mount="all", target=f"mask:{tmp_path / 'target.png'}", min_spacing=0.5, n_dirs=12, cell=0.5)
    problem = sites.site_problem(hall, ["vlp16:2"], fixed=[("vlp16", 2.0, 3.0, 0.0)], **kwargs)
    argv = ["--map", str(hall), "--sensor", "vlp16:2", "--target", kwargs["target"], "--min-spacing", "0.5"]
    argv += ["--n-dirs", "12", "--cell", "0.5", "--fixed", "vlp16@2,3,0", "--out", str(tmp_path / "plan")]
    cli = place_problem(argv)
    for field in ("grid", "mount", "target"):
        np.testing.assert_array_equal(getattr(problem, field), getattr(cli, field))
    assert problem.fixed == cli.fixed and problem.min_spacing == cli.min_spacing and problem.n_dirs == cli.n_dirs
    # the dark pixels are rows 2-3 (rows up), columns 2-5 of 0.25 m: row 1, columns 1-2 of 0.5 m
    assert problem.site.shape == (4, 8) and np.argwhere(problem.target).tolist() == [[1, 1], [1, 2]]


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(sensors=["nope"]), "unknown sensor 'nope'"),
        (dict(sensors=["vlp16:x"]), "sensors 'vlp16:x': the count after ':' must be a whole number >= 1"),
        (dict(sensors=[("vlp16", 0)]), "count of vlp16"),
        (dict(mount="near-walls:-1"), "mount 'near-walls:-1': near-walls takes a distance in metres >= 0"),
        (dict(target="near-walls:1"), "target must be 'all' or 'mask:IMAGE'"),
        # (3.1, 2.9) m is in the pillar's cell (row 3, column 8)
        (dict(fixed=[("vlp16", 3.1, 2.9, 0.0)]), r"fixed\[0\]: \(3.1, 2.9\) m is on a wall"),
        (dict(fixed=[("vlp16", 99.0, 0.0, 0.0)]), r"fixed\[0\]: point .* is off the map"),
        (dict(fixed=[("vlp16", 2.0, 3.0)]), "fixed must be a list of"),
        (dict(min_spacing=10.0), "min_spacing 10 m is longer than the map's diagonal"),
        (dict(min_spacing=-1.0), "min_spacing"),
        (dict(cell=0.1), "cell 0.1 m is smaller than the map's resolution 0.25 m"),
        (dict(resolution=0.1), "resolution is for plain image maps"),
    ],
)
def test_bad_input_names_the_parameter(hall, kwargs, message):
    kwargs = {"sensors": ["vlp16"], **kwargs}
    with pytest.raises(ValueError, match=message):
        sites.site_problem(hall, kwargs.pop("sensors"), **kwargs)


def test_an_image_map_needs_its_resolution(tmp_path):
    from PIL import Image

    Image.fromarray(np.full((4, 4), 255, np.uint8)).save(tmp_path / "plan.png")
    with pytest.raises(ValueError, match="is an image: give its resolution"):
        assemble.load_site(tmp_path / "plan.png")
    site, read = assemble.load_site(tmp_path / "plan.png", resolution=0.5)
    assert site is read and site.shape == (4, 4)

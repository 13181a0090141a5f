"""The `jaxlidar` command: `place` on the examples and on hand-built maps, its plan recomputed from
plan.yaml by an independent path, and every bad input as one line with exit status 2."""

import json
import math
import re
from importlib.metadata import entry_points

import numpy as np
import pytest
import yaml

from examples import make_examples
from jaxlidar import sites
from jaxlidar.cli import commands
from jaxlidar.reference.visibility import visible_mask
from jaxlidar.sites import FREE, OCCUPIED, MapFrame, Site

# The presets' datasheet figures, typed here rather than read from jaxlidar.sites.sensors (fov, max, min in m)
DATASHEET = {
    "sick-tim571": (270.0, 25.0, 0.05),
    "livox-mid70": (70.4, 90.0, 0.05),
    "vlp16": (360.0, 100.0, 1.0),
    "ouster-os1": (360.0, 40.0, 0.8),
    "livox-avia": (70.4, 190.0, 0.0),
}


def room(tmp_path, name="room", shape=(8, 10)):
    cells = np.full(shape, FREE, np.uint8)
    cells[0, :] = cells[-1, :] = cells[:, 0] = cells[:, -1] = OCCUPIED
    cells[4, 2:7] = OCCUPIED
    path = tmp_path / f"{name}.yaml"
    sites.save_ros_map(path, Site(cells, MapFrame(0.5, (-1.0, 2.0, 0.0))))
    return path


def recompute(out, map_yaml, n_dirs, cell=None):
    """Coverage of plan.yaml's sensors, from the map file and the datasheet figures: metres to
    cells by plain arithmetic, the plain-Python ray caster, every free cell a target."""
    site = sites.load_ros_map(map_yaml)
    if cell is not None:
        site = sites.resample(site, cell)
    grid = site.obstacles()
    res, (x0, y0, _) = site.frame.resolution, site.frame.origin
    plan = yaml.safe_load((out / "plan.yaml").read_text())
    masks = []
    for s in plan["sensors"]:
        c, r = math.floor((s["x"] - x0) / res), math.floor((s["y"] - y0) / res)
        d = round(s["yaw_deg"] * n_dirs / 360.0) % n_dirs
        assert [r, c, d] == s["cell"]
        fov, far, near = DATASHEET[s["model"]]
        masks.append(visible_mask(grid, (r, c, d), n_dirs, fov, far / res, None, near / res))
    covered = (np.sum(masks, axis=0) > 0) & ~grid
    return covered.sum() / (~grid).sum(), plan


def place(argv, capsys, err=False):
    """jaxlidar place's standard output (and, with ``err``, its standard error beside it)."""
    commands.main(["place"] + [str(a) for a in argv])
    captured = capsys.readouterr()
    return (captured.out, captured.err) if err else captured.out


@pytest.mark.e2e
def test_place_writes_a_plan_whose_coverage_an_independent_path_recomputes(tmp_path, capsys):
    out = tmp_path / "plan"
    printed = place(
        [
            "--map",
            room(tmp_path),
            "--sensor",
            "sick-tim571:2",
            "--fixed",
            "vlp16@0.75,2.75,0",
            "--n-dirs",
            "4",
            "--out",
            out,
        ],
        capsys,
    )
    assert "placed 2 sensor(s) on 8 x 10 cells of 0.5 m" in printed
    assert "memory plan: the table and the solvers' copies, about 0.00 GiB of a 4.00 GiB budget" in printed
    saved = json.loads((out / "plan.json").read_text())
    coverage, plan = recompute(out, tmp_path / "room.yaml", 4)
    assert saved["coverage"] == pytest.approx(coverage, abs=1e-12)
    assert [s["model"] for s in plan["sensors"]] == ["vlp16", "sick-tim571", "sick-tim571"] and plan["sensors"][0][
        "fixed"
    ]
    assert saved["coverage"] <= saved["upper_bound"] and 0 <= saved["gap"] < 1 and saved["target_cells"] == 43
    assert {"min_coverage_one_failed", "mean_coverage_one_failed"} <= set(saved["robustness"]) and saved[
        "objective"
    ] == "coverage"
    assert (out / "plan.png").read_bytes()[:4] == b"\x89PNG"


def test_place_with_a_learner_writes_a_plan_that_keeps_the_spacing_and_recounts(tmp_path, capsys):
    out = tmp_path / "plan"
    printed = place(
        [
            "--map",
            room(tmp_path),
            "--sensor",
            "sick-tim571:2",
            "--n-dirs",
            "4",
            "--method",
            "iql",
            "--seed",
            "1",
            "--min-spacing",
            "1.0",
            "--out",
            out,
        ],
        capsys,
    )
    assert "placed 2 sensor(s) on 8 x 10 cells of 0.5 m" in printed
    saved = json.loads((out / "plan.json").read_text())
    coverage, plan = recompute(out, tmp_path / "room.yaml", 4)
    assert saved["coverage"] == pytest.approx(coverage, abs=1e-12) and coverage > 0
    assert (
        saved["method"] == "iql"
        and "IQL, the best state of its" in saved["status"]
        and "(seed 1, 40,000 env steps" in saved["status"]
    )
    (a, b) = [s["cell"][:2] for s in plan["sensors"]]
    assert (a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 >= 2**2  # 1.0 m = 2 cells
    assert saved["coverage"] <= saved["upper_bound"]


def test_place_with_the_gain_network_keeps_the_rules_and_recounts(tmp_path, capsys):
    """--method learned on the office example: the packaged network, no training, sensors on the
    mount rule's cells at the spacing, the coverage recounted apart and under the bound."""
    map_yaml = tmp_path / "office.yaml"
    sites.save_ros_map(map_yaml, make_examples.EXAMPLES["office"]())
    out = tmp_path / "plan"
    printed = place(
        [
            "--map",
            map_yaml,
            "--cell",
            "0.25",
            "--sensor",
            "livox-mid70:3",
            "--mount",
            "near-walls:0.5",
            "--min-spacing",
            "1.5",
            "--method",
            "learned",
            "--verify",
            "8",
            "--out",
            out,
        ],
        capsys,
    )
    saved = json.loads((out / "plan.json").read_text())
    coverage, plan = recompute(out, map_yaml, 24, cell=0.25)
    assert (
        saved["method"] == "learned"
        and "gain network (its 8 best positions checked a step), placed in" in saved["status"]
    )
    assert saved["coverage"] == pytest.approx(coverage, abs=1e-12) and 0.3 < coverage <= saved["upper_bound"]
    cells = [s["cell"][:2] for s in plan["sensors"]]
    grid = sites.resample(sites.load_ros_map(map_yaml), 0.25).obstacles()
    from scipy import ndimage

    near = ndimage.distance_transform_edt(~grid) <= 0.5 / 0.25 + 1e-9  # within 0.5 m of a wall cell's centre
    assert all(near[r, c] and not grid[r, c] for r, c in cells)
    assert all(
        (a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 >= 6**2 for i, a in enumerate(cells) for b in cells[i + 1 :]
    )  # 1.5 m
    assert "placed 3 sensor(s)" in printed


def test_the_gain_network_places_where_greedy_cannot_keep_the_spacing(tmp_path, capsys):
    """Three sensors 5 m apart on the office at 0.5 m cells: greedy's first picks leave no cell at
    the spacing (a one-line error); the packaged network's placement keeps it, its plan bounded
    without greedy's (at its own placement, here no better than every target cell)."""
    argv = ["--map", "examples/office.yaml", "--cell", "0.5", "--sensor", "livox-mid70:3", "--min-spacing", "5"]
    with pytest.raises(SystemExit) as exc:
        place(argv + ["--method", "greedy", "--out", tmp_path / "greedy"], capsys)
    assert exc.value.code == 2 and "greedy could not fit 3 sensors" in capsys.readouterr().err
    place(argv + ["--method", "learned", "--out", tmp_path / "learned"], capsys)
    saved = json.loads((tmp_path / "learned" / "plan.json").read_text())
    cells = [s["cell"][:2] for s in saved["sensors"]]
    assert len(cells) == 3 and all(
        (a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 >= 10**2 for i, a in enumerate(cells) for b in cells[i + 1 :]
    )
    assert 0 < saved["coverage"] <= saved["upper_bound"] and "placement: gain network" in saved["status"]


@pytest.mark.parametrize(
    "name,sensors",
    [
        ("office", ["livox-mid70:2", "vlp16:1"]),
        ("warehouse", ["sick-tim571:3"]),
        ("intersection", ["ouster-os1:1", "livox-avia:2"]),
    ],
)
@pytest.mark.e2e
def test_place_works_on_the_three_examples(tmp_path, capsys, name, sensors):
    map_yaml = tmp_path / f"{name}.yaml"
    sites.save_ros_map(map_yaml, make_examples.EXAMPLES[name]())  # the committed files are this, regenerated
    assert (make_examples.HERE / f"{name}.yaml").exists()
    out = tmp_path / "plan"
    argv = [
        "--map",
        map_yaml,
        "--cell",
        "0.25",
        "--n-dirs",
        "8",
        "--mount",
        "near-walls:0.5",
        "--min-spacing",
        "1.0",
        "--time-limit",
        "3",
        "--out",
        out,
    ]
    place(argv + [x for s in sensors for x in ("--sensor", s)], capsys)
    saved = json.loads((out / "plan.json").read_text())
    assert saved["coverage"] == pytest.approx(recompute(out, map_yaml, 8, cell=0.25)[0], abs=1e-12)
    assert saved["coverage"] > 0.3 and saved["upper_bound"] >= saved["coverage"]


def test_the_committed_examples_are_what_the_script_draws():
    for name, make in make_examples.EXAMPLES.items():
        np.testing.assert_array_equal(sites.load_ros_map(make_examples.HERE / f"{name}.yaml").cells, make().cells)


def bad_inputs(tmp_path):
    good = room(tmp_path)
    (tmp_path / "bomb.pgm").write_bytes(b"P5\n100000 100000\n255\n")  # a header claiming 10^10 pixels
    (tmp_path / "bomb.yaml").write_text(
        "image: bomb.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    (tmp_path / "far.yaml").write_text(
        "image: room.pgm\nresolution: 1.0e+308\norigin: [0, 0, 0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    (tmp_path / "broken.yaml").write_text("image: [\n")
    walls = tmp_path / "walls.yaml"
    sites.save_ros_map(walls, Site(np.full((3, 3), OCCUPIED, np.uint8), MapFrame(0.5)))
    base = ["--sensor", "vlp16", "--out", tmp_path / "out"]
    yield ["--map", tmp_path / "missing.yaml"] + base, "map YAML .*missing.yaml does not exist"
    yield ["--map", tmp_path / "broken.yaml"] + base, "is not valid YAML"
    yield ["--map", walls] + base, "the map has no free cell"
    yield ["--map", good, "--mount", "near-walls:0.1", "--cell", "0.5"] + base, "no mountable cell"
    yield (
        ["--map", good, "--sensor", "velodyne", "--out", tmp_path / "o"],
        "unknown sensor 'velodyne'; presets: livox-mid70",
    )
    yield ["--map", good, "--sensor", "vlp16:100", "--out", tmp_path / "o"], "100 sensors but only 43 mountable cells"
    yield ["--map", good, "--cell", "0.25"] + base, r"--cell 0.25 m is smaller than the map's resolution 0.5 m"
    yield ["--map", good, "--min-spacing", "-1"] + base, "--min-spacing must be >= 0 metres"
    yield (
        ["--map", good, "--sensor", "vlp16:two", "--out", tmp_path / "o"],
        "the count after ':' must be a whole number",
    )
    yield (
        ["--map", good, "--mount", "walls"] + base,
        "--mount must be 'all', 'near-walls:D' \\(metres\\) or 'mask:IMAGE'",
    )
    yield ["--map", good, "--fixed", "vlp16@99,0,0"] + base, r"point \(x=99.0, y=0.0\) m is off the map"
    yield ["--map", good, "--resolution", "0.1"] + base, "--resolution is for plain image maps"
    yield ["--map", good, "--threshold", "0.3"] + base, "--threshold is for plain image maps"
    yield ["--map", good, "--sensor", "vlp16:", "--out", tmp_path / "o"], "the count after ':' must be a whole number"
    yield (
        ["--map", good, "--fixed", "vlp16@-0.75,2.25,0"] + base,
        r"--fixed vlp16@-0.75,2.25,0: \(-0.75, 2.25\) m is on a wall",
    )
    yield ["--map", good, "--fixed", "vlp16@1e300,1,0"] + base, r"--fixed vlp16@1e300,1,0: point .* is off the map"
    yield ["--map", good, "--min-spacing", "1e300"] + base, "--min-spacing 1e\\+300 m is longer than the map's diagonal"
    yield ["--map", good, "--n-dirs", "100000"] + base, r"--n-dirs must be in \[1, 360\]"
    yield (
        ["--map", good, "--sensor", "vlp16:\u00b2", "--out", tmp_path / "o"],
        "the count after ':' must be a whole number",
    )
    yield ["--map", good, "--sensor", "vlp16", "--out", ""], "--out must be a folder path"
    yield ["--map", tmp_path / "bomb.yaml"] + base, "has too many pixels for a site map"
    yield ["--map", tmp_path / "far.yaml"] + base, r"resolution must be in \(0.0, 1000.0\]"
    yield ["--map", good, "--memory-budget-mb", "0"] + base, "--memory-budget-mb must be >= 1 MiB"
    yield ["--map", good, "--seed", "-1"] + base, r"--seed must be in \[0, 2147483647\]"
    yield ["--map", good, "--method", "qmix"] + base, "argument --method: invalid choice: 'qmix'"
    # DQN's replay: 20,000 steps x 2 x (a 2 x 2 x 4 image + 6 floats) = 1.6 MB, over 1 MiB
    yield (
        ["--map", good, "--method", "dqn", "--memory-budget-mb", "1"] + base,
        "--method dqn on this site needs about 2 MiB besides the table",
    )
    # 80 cells x 360 headings x 3 words x 4 B = 345,600 B, six copies 2 MiB: over 1 MiB; IQL trains on that table
    yield (
        ["--map", good, "--n-dirs", "360", "--method", "iql", "--memory-budget-mb", "1"] + base,
        "--method iql needs the site's dense table, about 2 MiB .* over the memory budget of 1 MiB",
    )
    # streamed: 3,359 free cells x 360 headings x 128 B of the search's arrays (148 MiB), the sets' build (one chunk of
    # bit sets and their counts, 3 MiB; the runs) and the masks: 154 MiB, over 10 MiB
    big = room(tmp_path, "big", (60, 60))
    yield (
        ["--map", big, "--n-dirs", "360", "--memory-budget-mb", "10"] + base,
        "the site's visible sets need about 154 MiB even streamed .* over the memory budget of 10 MiB",
    )
    # the gain network scores one model of its 24 headings and 70.4 degree field of view
    yield (
        ["--map", good, "--method", "learned", "--n-dirs", "8", "--sensor", "livox-mid70", "--out", tmp_path / "o"],
        "give --n-dirs 24",
    )
    yield (
        ["--map", good, "--method", "learned"] + base,
        "trained for a 70.4 degree field of view .* vlp16 has 360 degrees",
    )
    yield (
        [
            "--map",
            good,
            "--method",
            "learned",
            "--sensor",
            "livox-mid70",
            "--sensor",
            "livox-avia",
            "--out",
            tmp_path / "o",
        ],
        "places one sensor model",
    )
    yield (
        [
            "--map",
            good,
            "--method",
            "learned",
            "--objective",
            "worst-failure",
            "--sensor",
            "livox-mid70",
            "--out",
            tmp_path / "o",
        ],
        "--method learned places for coverage",
    )
    yield ["--map", good, "--verify", "3"] + base, "--verify is for --method learned, not --method optimum"
    yield ["--map", good, "--method", "iql", "--network", "n.npz"] + base, "--network is for --method learned"
    yield (
        ["--map", good, "--method", "learned", "--sensor", "livox-mid70", "--verify", "-1", "--out", tmp_path / "o"],
        r"--verify must be in \[0, \d+\]",
    )
    yield (
        [
            "--map",
            good,
            "--method",
            "learned",
            "--sensor",
            "livox-mid70",
            "--network",
            tmp_path / "none.npz",
            "--out",
            tmp_path / "o",
        ],
        "none.npz' does not exist",
    )


def test_the_environment_s_memory_budget_holds_unless_the_flag_says_otherwise(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("JAXLIDAR_MEMORY_BUDGET_MB", "1")  # the 360-heading room's table is 2 MiB with its copies
    argv = [
        "--map",
        room(tmp_path),
        "--sensor",
        "vlp16",
        "--n-dirs",
        "360",
        "--objective",
        "worst-failure",
        "--out",
        tmp_path / "out",
    ]
    with pytest.raises(SystemExit):
        place(argv, capsys)
    assert "over the memory budget of 1 MiB" in capsys.readouterr().err
    assert "of a 0.01 GiB budget" in place(argv + ["--memory-budget-mb", "10"], capsys)


@pytest.mark.e2e
def test_a_site_whose_table_would_not_fit_is_placed_from_streamed_sets(tmp_path, capsys):
    """A 24 x 30 room at 360 headings: its table with the solvers' copies is 143 MiB, its
    streamed sets and search about 30 MiB. Under 64 MiB the sets are taken: the same greedy
    placement as the table's, a bound from the streamed Lagrangian, recounted independently."""
    room_yaml = room(tmp_path, shape=(24, 30))
    out, dense_out = tmp_path / "plan", tmp_path / "dense"
    argv = [
        "--map",
        room_yaml,
        "--sensor",
        "sick-tim571:2",
        "--n-dirs",
        "360",
        "--method",
        "greedy",
        "--min-spacing",
        "1.0",
    ]
    printed, bar = place(argv + ["--memory-budget-mb", "64", "--out", out], capsys, err=True)
    assert "memory plan: the streamed visible sets (the dense table would not fit" in printed
    # the progress bar, on standard error: the sweep chunk by chunk, then the solve
    assert (
        "jaxlidar place:" in bar
        and re.search(r"visibility: ([\d,]+) of \1 mountable cells swept", bar)
        and "solving (greedy)" in bar
    )
    assert "the bound's LP" not in printed  # --method greedy: no LP
    place(argv + ["--out", dense_out], capsys)
    saved, dense = (json.loads((o / "plan.json").read_text()) for o in (out, dense_out))
    assert saved["coverage"] == pytest.approx(recompute(out, room_yaml, 360)[0], abs=1e-12)
    assert saved["sensors"] == dense["sensors"] and saved["upper_bound"] == dense["upper_bound"]
    printed = place(
        [
            "--map",
            room_yaml,
            "--sensor",
            "sick-tim571:2",
            "--sensor",
            "vlp16:1",
            "--n-dirs",
            "360",
            "--time-limit",
            "2",
            "--memory-budget-mb",
            "128",
            "--out",
            tmp_path / "opt",
        ],
        capsys,
    )  # the table: 287 MiB
    assert (
        "of a 0.12 GiB budget (--memory-budget-mb); the bound's LP may then take the rest of the budget, less 1 GiB"
        in printed
    )
    saved = json.loads((tmp_path / "opt" / "plan.json").read_text())
    assert saved["coverage"] == pytest.approx(recompute(tmp_path / "opt", room_yaml, 360)[0], abs=1e-12)
    assert "greedy + 1-swap under the rules" in saved["status"] and saved["coverage"] <= saved["upper_bound"]


def test_bad_input_is_one_line_and_exit_status_2(tmp_path, capsys):
    cases = list(bad_inputs(tmp_path))
    for argv, message in cases:
        with pytest.raises(SystemExit) as exc:
            place(argv, capsys)
        err = capsys.readouterr().err.strip()
        assert exc.value.code == 2, (argv, err)
        assert len(err.splitlines()) == 1 and err.startswith("jaxlidar place: error: "), err
        assert re.search(message, err), (message, err)
    assert len(cases) == 36
    assert not (tmp_path / "out").exists()  # nothing is created before the input is checked


def test_sensors_lists_every_preset_with_its_source_and_the_script_is_installed(capsys):
    commands.main(["sensors"])
    printed = capsys.readouterr().out
    for name in DATASHEET:
        assert name in printed
    assert "sources:" in printed
    (script,) = [e for e in entry_points(group="console_scripts") if e.name == "jaxlidar"]
    assert script.value == "jaxlidar.cli.commands:main"
    with pytest.raises(SystemExit) as exc:
        commands.main(["place", "--help"])
    assert exc.value.code == 0 and "proven bound" in capsys.readouterr().out


def test_mount_and_target_masks_from_images_of_the_map_s_size(tmp_path, capsys):
    from PIL import Image

    map_yaml = room(tmp_path)
    paint = np.full((8, 10), 255, np.uint8)  # image rows top down: image row j is grid row 7 - j
    paint[6, 1:4] = 0  # grid row 1, columns 1-3: the only mountable cells
    Image.fromarray(paint).save(tmp_path / "mount.png")
    target = np.full((8, 10), 255, np.uint8)
    target[1:4, :] = 0  # grid rows 4-6, where free: what must be seen
    Image.fromarray(target).save(tmp_path / "target.png")
    out = tmp_path / "plan"
    place(
        [
            "--map",
            map_yaml,
            "--sensor",
            "sick-tim571:2",
            "--n-dirs",
            "4",
            "--mount",
            f"mask:{tmp_path / 'mount.png'}",
            "--target",
            f"mask:{tmp_path / 'target.png'}",
            "--out",
            out,
        ],
        capsys,
    )
    saved = json.loads((out / "plan.json").read_text())
    assert {tuple(s["cell"][:2]) for s in saved["sensors"]} <= {(1, 1), (1, 2), (1, 3)}
    free = ~sites.load_ros_map(map_yaml).obstacles()
    assert saved["target_cells"] == int(free[4:7].sum()) == saved["rules"]["target_cells"]
    Image.fromarray(paint[:4]).save(tmp_path / "small.png")
    with pytest.raises(SystemExit):
        place(
            ["--map", map_yaml, "--sensor", "vlp16", "--mount", f"mask:{tmp_path / 'small.png'}", "--out", out], capsys
        )
    assert "the mask image is 10 x 4 pixels, the map's 10 x 8" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        place(["--map", map_yaml, "--sensor", "vlp16", "--target", "near-walls:1", "--out", out], capsys)
    assert "--target must be 'all' or 'mask:IMAGE'" in capsys.readouterr().err


def test_place_for_the_worst_single_failure(tmp_path, capsys):
    out = tmp_path / "plan"
    printed = place(
        [
            "--map",
            room(tmp_path),
            "--sensor",
            "sick-tim571:3",
            "--n-dirs",
            "4",
            "--objective",
            "worst-failure",
            "--out",
            out,
        ],
        capsys,
    )
    saved = json.loads((out / "plan.json").read_text())
    rob = saved["robustness"]
    assert saved["objective"] == "worst-failure" and "one sensor failed: >= " in printed and "(proven bound" in printed
    assert rob["min_coverage_one_failed"] <= rob["min_coverage_one_failed_upper_bound"] <= 1.0


def test_the_benchmark_s_sites_are_what_place_solves_on_their_written_maps(tmp_path):
    """``experiments.bench_sites --via-place`` runs each row as `jaxlidar place` on the site's map
    written to disk: the problem the command reads from the file and flags is the benchmark's own,
    cell for cell (map, mount cells, target, sensors, spacing, headings)."""
    from experiments import bench_sites

    argv = bench_sites.place_argv("office", tmp_path)
    assert argv == [
        "--map",
        str(tmp_path / "office.yaml"),
        "--sensor=livox-mid70:2",
        "--sensor=vlp16:1",
        "--sensor=sick-tim571:1",
        "--mount",
        "near-walls:0.3",
        "--min-spacing",
        "1.5",
        "--time-limit",
        "55",
        "--out",
        str(tmp_path / "office-plan"),
    ]
    assert bench_sites.place_argv("256", tmp_path, time_limit=7)[-5:] == [
        "all",
        "--time-limit",
        "7",
        "--out",
        str(tmp_path / "256-plan"),
    ]
    for name in bench_sites.SITES:
        ours, placed = bench_sites.site_problem(name), commands.place_problem(bench_sites.place_argv(name, tmp_path))
        assert np.array_equal(placed.grid, ours.grid) and np.array_equal(placed.mount, ours.mount), name
        assert np.array_equal(placed.target, ours.target) and placed.site.frame == ours.site.frame, name
        assert (placed.sensors, placed.min_spacing, placed.n_dirs, placed.fixed) == (
            ours.sensors,
            ours.min_spacing,
            24,
            (),
        ), name

"""Site maps: map_server's loading rule on hand-built files, resampling against brute force, the
metre frame, saving round trips, and bad files with clear errors."""

import math
from fractions import Fraction

import numpy as np
import pytest
from PIL import Image

from jaxlidar import sites
from jaxlidar.reference.visibility import visible_mask
from jaxlidar.sites import FREE, OCCUPIED, UNKNOWN, MapFrame, Site


def write_pgm(path, rows):
    """An 8-bit binary PGM written byte by byte (rows top to bottom, as the file stores them)."""
    rows = np.asarray(rows, np.uint8)
    path.write_bytes(f"P5\n{rows.shape[1]} {rows.shape[0]}\n255\n".encode() + rows.tobytes())


def write_yaml(
    path, image="map.pgm", resolution=0.05, origin="[0.0, 0.0, 0.0]", negate=0, occ=0.65, free=0.196, mode=None
):
    lines = [
        f"image: {image}",
        f"resolution: {resolution}",
        f"origin: {origin}",
        f"negate: {negate}",
        f"occupied_thresh: {occ}",
        f"free_thresh: {free}",
    ] + ([f"mode: {mode}"] if mode else [])
    path.write_text("\n".join(lines) + "\n")
    return path


def reference_classes(pixels, has_alpha, mode, negate, occ_th, free_th):
    """map_server's image_loader loop, pixel by pixel (its (i, j) with j from the top), mapped to
    our three classes; rows returned bottom first as the OccupancyGrid stores them."""
    h, w, n = pixels.shape
    out = np.zeros((h, w), np.uint8)
    avg_channels = n if (mode == "trinary" or not has_alpha) else n - 1
    for j in range(h):
        for i in range(w):
            color_avg = sum(int(pixels[j, i, k]) for k in range(avg_channels)) / avg_channels
            if negate:
                color_avg = 255 - color_avg
            if mode == "raw":
                value = int(color_avg)
                kind = (
                    UNKNOWN
                    if value > 100
                    else (OCCUPIED if value / 100 > occ_th else FREE if value / 100 < free_th else UNKNOWN)
                )
            else:
                occ = (255 - color_avg) / 255.0
                kind = OCCUPIED if occ > occ_th else FREE if occ < free_th else UNKNOWN
            out[h - j - 1, i] = kind
    return out


def test_trinary_grey_map_hand_worked(tmp_path):
    # top row: black, white, 205 (map_saver's unknown); bottom row: white, 100 (p = 0.61), 80 (p = 0.686)
    write_pgm(tmp_path / "map.pgm", [[0, 255, 205], [255, 100, 80]])
    site = sites.load_ros_map(write_yaml(tmp_path / "map.yaml", origin="[-1.0, 2.0, 0.0]"))
    # the image's top row is the grid's last row (+y up)
    assert site.cells.tolist() == [[FREE, UNKNOWN, OCCUPIED], [OCCUPIED, FREE, UNKNOWN]]
    assert site.frame == MapFrame(0.05, (-1.0, 2.0, 0.0))
    assert site.obstacles().tolist() == [[False, True, True], [True, False, True]]
    assert site.obstacles(unknown="free").tolist() == [[False, False, True], [True, False, False]]
    assert site.counts() == {"free": 2, "occupied": 2, "unknown": 2}


def test_negate_and_thresholds_are_strict(tmp_path):
    # with negate, white is occupied; p exactly at a threshold is unknown (map_server's > and <)
    write_pgm(tmp_path / "map.pgm", [[255, 0, 51, 204]])  # negated p = 1, 0, 0.2, 0.8
    site = sites.load_ros_map(write_yaml(tmp_path / "map.yaml", negate=1, occ=0.8, free=0.2))
    assert site.cells.tolist() == [[OCCUPIED, FREE, UNKNOWN, UNKNOWN]]


def test_colour_images_average_alpha_only_in_trinary(tmp_path):
    # RGBA (90, 90, 90, 255): trinary averages alpha in: (90*3 + 255)/4 = 131.25, p = 0.485 -> unknown;
    # scale leaves it out: 90, p = 0.647 -> occupied at occupied_thresh 0.6
    Image.fromarray(np.array([[[90, 90, 90, 255]]], np.uint8)).save(tmp_path / "map.png")
    tri = sites.load_ros_map(write_yaml(tmp_path / "tri.yaml", image="map.png", occ=0.6, free=0.1))
    scale = sites.load_ros_map(write_yaml(tmp_path / "scale.yaml", image="map.png", occ=0.6, free=0.1, mode="scale"))
    assert tri.cells.tolist() == [[UNKNOWN]] and scale.cells.tolist() == [[OCCUPIED]]


def test_raw_mode_reads_values_as_percent(tmp_path):
    write_pgm(tmp_path / "map.pgm", [[0, 19, 50, 66, 100, 101, 255]])
    site = sites.load_ros_map(write_yaml(tmp_path / "map.yaml", mode="raw", occ=0.65, free=0.2))
    assert site.cells.tolist() == [[FREE, FREE, UNKNOWN, OCCUPIED, OCCUPIED, UNKNOWN, UNKNOWN]]


@pytest.mark.parametrize("channels", ["L", "LA", "RGB", "RGBA"])
def test_every_mode_matches_map_server_s_loop_on_random_images(tmp_path, channels, rng):
    n = len(channels)
    pixels = rng.integers(0, 256, (5, 7, n), dtype=np.uint8)
    pixels[0, 0, -1] = 0  # a transparent pixel where there is alpha
    Image.fromarray(pixels[:, :, 0] if n == 1 else pixels).save(tmp_path / "map.png")
    has_alpha = channels.endswith("A")
    # the surface SDL_image hands map_server: grey+alpha comes as RGBA, the grey three times
    surface = np.concatenate([pixels[:, :, :1]] * 3 + [pixels[:, :, 1:]], axis=2) if channels == "LA" else pixels
    for mode in sites.MODES:
        for negate in (0, 1):
            site = sites.load_ros_map(
                write_yaml(tmp_path / "map.yaml", image="map.png", negate=negate, occ=0.55, free=0.3, mode=mode)
            )
            np.testing.assert_array_equal(site.cells, reference_classes(surface, has_alpha, mode, negate, 0.55, 0.3))


def test_grey_alpha_walls_and_palette_indices_as_map_server_reads_them(tmp_path):
    # an opaque black pixel of a grey+alpha image: (0 * 3 + 255) / 4 in trinary, p = 0.75: a wall
    Image.fromarray(np.array([[[0, 255], [255, 255]]], np.uint8)).save(tmp_path / "la.png")
    assert sites.load_ros_map(write_yaml(tmp_path / "la.yaml", image="la.png")).cells.tolist() == [[OCCUPIED, FREE]]
    pal = Image.fromarray(np.array([[0, 1]], np.uint8), "P")
    pal.putpalette([255, 255, 255, 0, 0, 0] + [0] * 762)  # index 0 is white, 1 is black
    pal.save(tmp_path / "pal.png")
    # map_server averages the index (0 and 1: both dark), not the colour
    assert sites.load_ros_map(write_yaml(tmp_path / "pal.yaml", image="pal.png")).cells.tolist() == [
        [OCCUPIED, OCCUPIED]
    ]
    Image.fromarray(np.array([[True, False]])).save(tmp_path / "bits.png")
    with pytest.raises(ValueError, match="has pixel mode 1"):
        sites.load_ros_map(write_yaml(tmp_path / "bits.yaml", image="bits.png"))


def test_numbers_in_exponent_form_read_as_yaml_cpp_reads_them(tmp_path):
    write_pgm(tmp_path / "map.pgm", [[0, 255]])
    site = sites.load_ros_map(
        write_yaml(tmp_path / "map.yaml", resolution="5e-2", origin="[1e1, -2.5e0, 0]", occ="6.5e-1")
    )
    assert site.frame == MapFrame(0.05, (10.0, -2.5, 0.0)) and site.cells.tolist() == [[OCCUPIED, FREE]]


def test_image_path_is_relative_to_the_yaml_or_absolute(tmp_path):
    (tmp_path / "img").mkdir()
    write_pgm(tmp_path / "img" / "a.pgm", [[0, 255]])
    rel = sites.load_ros_map(write_yaml(tmp_path / "rel.yaml", image="img/a.pgm"))
    absolute = sites.load_ros_map(write_yaml(tmp_path / "abs.yaml", image=str(tmp_path / "img" / "a.pgm")))
    assert rel.cells.tolist() == absolute.cells.tolist() == [[OCCUPIED, FREE]]


def test_frame_hand_worked_with_and_without_yaw():
    frame = MapFrame(0.5, (1.0, 2.0, 0.0))
    assert tuple(map(float, frame.centre_of(0, 0))) == (1.25, 2.25)
    assert tuple(map(float, frame.centre_of(3, 1))) == (1.75, 3.75)  # row r is +y, column c is +x
    assert tuple(map(int, frame.cell_of(1.74, 3.99))) == (3, 1)
    turned = MapFrame(0.5, (1.0, 2.0, math.pi / 2))  # the map's +x points along the world's +y
    x, y = turned.centre_of(0, 1)
    assert (float(x), float(y)) == pytest.approx((0.75, 2.75))
    assert tuple(map(int, turned.cell_of(0.75, 2.75))) == (0, 1)
    assert float(turned.yaw_deg(0.0)) == pytest.approx(90.0) and float(turned.yaw_deg(300.0)) == pytest.approx(30.0)
    assert float(turned.heading_deg(30.0)) == pytest.approx(300.0)


def test_frame_round_trips_every_cell_centre(rng):
    for _ in range(5):
        frame = MapFrame(
            float(rng.uniform(0.01, 1.0)), tuple(map(float, rng.uniform(-50, 50, 2))) + (float(rng.uniform(-4, 4)),)
        )
        r, c = np.meshgrid(np.arange(20), np.arange(30), indexing="ij")
        rr, cc = frame.cell_of(*frame.centre_of(r, c))
        np.testing.assert_array_equal(rr, r)
        np.testing.assert_array_equal(cc, c)


def test_site_cell_of_refuses_points_off_the_map():
    site = Site(np.zeros((2, 3), np.uint8), MapFrame(1.0))
    assert tuple(map(int, site.cell_of(2.5, 1.5))) == (1, 2)
    with pytest.raises(ValueError, match=r"point \(x=3.0, y=0.5\) m is off the map"):
        site.cell_of(3.0, 0.5)


def test_unknown_cells_block_sight_by_default():
    cells = np.zeros((1, 5), np.uint8)
    cells[0, 2] = UNKNOWN
    site = Site(cells, MapFrame(0.1))
    pose = (0, 0, 0)  # heading 0 looks along +x, through the unknown cell
    opaque = visible_mask(site.obstacles(), pose)
    free = visible_mask(site.obstacles(unknown="free"), pose)
    assert opaque.tolist() == [[True, True, False, False, False]]
    assert free.tolist() == [[True] * 5]


def resample_reference(cells, f):
    """Brute force in exact rationals: output cell (i, j) covers [i f, (i + 1) f) x [j f, (j + 1) f)
    input cells; an input cell overlapping it with positive area counts; whole output cells only."""
    f = Fraction(f).limit_denominator(1000)
    h, w = cells.shape
    ho, wo = math.floor(h / f), math.floor(w / f)
    out = np.zeros((ho, wo), np.uint8)
    for i in range(ho):
        for j in range(wo):
            seen = set()
            for r in range(h):
                for c in range(w):
                    if r < (i + 1) * f and r + 1 > i * f and c < (j + 1) * f and c + 1 > j * f:
                        seen.add(int(cells[r, c]))
            out[i, j] = OCCUPIED if OCCUPIED in seen else FREE if seen == {FREE} else UNKNOWN
    return out


@pytest.mark.parametrize("factor", [1, 2, 3, 1.5, 2.5, 4])
def test_resampling_matches_brute_force(rng, factor):
    for _ in range(4):
        h, w = rng.integers(math.ceil(factor), 12, 2)
        cells = rng.choice(np.array([FREE, OCCUPIED, UNKNOWN], np.uint8), (h, w), p=[0.8, 0.1, 0.1])
        site = Site(cells, MapFrame(0.05, (1.0, -2.0, 0.3)))
        out = sites.resample(site, 0.05 * factor)
        np.testing.assert_array_equal(out.cells, resample_reference(cells, factor))
        assert out.frame == MapFrame(0.05 * factor, (1.0, -2.0, 0.3))


def test_a_one_pixel_wall_survives_coarsening():
    cells = np.zeros((10, 10), np.uint8)
    cells[:, 5] = OCCUPIED  # a wall one 5 cm pixel thick
    out = sites.resample(Site(cells, MapFrame(0.05)), 0.20)
    assert out.shape == (2, 2)  # whole 4-pixel cells: pixels 8-9 of each axis are dropped
    assert out.cells[:, 1].tolist() == [OCCUPIED] * 2  # the wall, in every row
    assert out.cells[:, 0].tolist() == [FREE, FREE]
    with pytest.raises(ValueError, match="cell_size 1.0 m is larger than the map"):
        sites.resample(Site(cells, MapFrame(0.05)), 1.0)


def test_save_writes_what_map_saver_writes_and_loads_back(tmp_path, rng):
    cells = rng.choice(np.array([FREE, OCCUPIED, UNKNOWN], np.uint8), (6, 9))
    site = Site(cells, MapFrame(0.07, (-3.5, 12.25, 0.5)))
    sites.save_ros_map(tmp_path / "out" / "site.yaml", site)
    raw = (tmp_path / "out" / "site.pgm").read_bytes()
    assert raw.startswith(b"P5\n9 6\n255\n")
    pixels = np.frombuffer(raw[len(b"P5\n9 6\n255\n") :], np.uint8).reshape(6, 9)
    np.testing.assert_array_equal(pixels[::-1], np.choose(cells, [254, 0, 205]))
    back = sites.load_ros_map(tmp_path / "out" / "site.yaml")
    np.testing.assert_array_equal(back.cells, cells)
    assert back.frame == site.frame


def test_plain_image_threshold_and_transparency(tmp_path):
    rgba = np.array([[[0, 0, 0, 255], [200, 200, 200, 255], [128, 128, 128, 255], [0, 0, 0, 0]]], np.uint8)
    Image.fromarray(rgba).save(tmp_path / "plan.png")
    site = sites.load_image_map(tmp_path / "plan.png", 0.1, threshold=0.4)
    assert site.cells.tolist() == [[OCCUPIED, FREE, OCCUPIED, UNKNOWN]]  # 128: p = 0.498 > 0.4
    assert sites.load_image_map(tmp_path / "plan.png", 0.1, threshold=0.6).cells.tolist() == [
        [OCCUPIED, FREE, FREE, UNKNOWN]
    ]
    Image.fromarray(np.full((8, 8), 255, np.uint8)).save(tmp_path / "white.jpg")
    assert sites.load_image_map(tmp_path / "white.jpg", 0.05).counts() == {"free": 64, "occupied": 0, "unknown": 0}


def bad_yaml_cases(tmp_path):
    write_pgm(tmp_path / "map.pgm", [[0, 255]])
    (tmp_path / "notes.txt").write_text("not an image")
    Image.fromarray(np.zeros((2, 2), np.uint16) + 1000).save(tmp_path / "deep.png")
    yield "does not exist", tmp_path / "missing.yaml"
    (tmp_path / "broken.yaml").write_text("image: [unclosed\n")
    yield "is not valid YAML", tmp_path / "broken.yaml"
    (tmp_path / "list.yaml").write_text("- 1\n- 2\n")
    yield "must be a mapping", tmp_path / "list.yaml"
    (tmp_path / "short.yaml").write_text("image: map.pgm\nresolution: 0.05\n")
    yield "lacks origin, negate, occupied_thresh, free_thresh", tmp_path / "short.yaml"
    yield r"resolution must be in \(0.0, 1000.0\]", write_yaml(tmp_path / "r.yaml", resolution=0)
    yield r"origin must be \[x, y, yaw\]", write_yaml(tmp_path / "o.yaml", origin="[1, 2]")
    yield "negate must be 0 or 1", write_yaml(tmp_path / "n.yaml", negate=2)
    yield r"occupied_thresh must be in \[0.0, 1.0\]", write_yaml(tmp_path / "t.yaml", occ=1.5)
    yield "free_thresh must be <= occupied_thresh", write_yaml(tmp_path / "f.yaml", occ=0.2, free=0.5)
    yield "mode must be one of trinary, scale, raw", write_yaml(tmp_path / "m.yaml", mode="fancy")
    yield "map image .* does not exist", write_yaml(tmp_path / "i.yaml", image="nope.pgm")
    yield "is not a readable image", write_yaml(tmp_path / "x.yaml", image="notes.txt")
    yield "8-bit grey", write_yaml(tmp_path / "d.yaml", image="deep.png")


def test_bad_map_files_fail_with_one_clear_error(tmp_path):
    cases = list(bad_yaml_cases(tmp_path))
    for message, path in cases:
        with pytest.raises(ValueError, match=message):
            sites.load_ros_map(path)
    assert len(cases) == 13


def test_bad_sites_and_settings_are_refused(tmp_path):
    with pytest.raises(ValueError, match="cells must hold only"):
        Site(np.array([[0, 3]]), MapFrame(0.1))
    with pytest.raises(ValueError, match="cells must be a 2-D array"):
        Site(np.zeros(3, np.uint8), MapFrame(0.1))
    with pytest.raises(ValueError, match="cells must be integers"):
        Site(np.zeros((2, 2), bool), MapFrame(0.1))
    with pytest.raises(ValueError, match="frame must be a MapFrame"):
        Site(np.zeros((2, 2), np.uint8), 0.1)
    with pytest.raises(ValueError, match="resolution must be in"):
        MapFrame(-0.1)
    site = Site(np.zeros((4, 4), np.uint8), MapFrame(0.1))
    with pytest.raises(ValueError, match=r"cell_size must be >= the map's resolution 0.1 m"):
        sites.resample(site, 0.05)
    with pytest.raises(ValueError, match="unknown must be 'opaque' or 'free'"):
        site.obstacles(unknown="maybe")
    with pytest.raises(ValueError, match="must end in .yaml or .yml"):
        sites.save_ros_map(tmp_path / "site.pgm", site)
    with pytest.raises(ValueError, match=r"threshold must be in \(0.0, 1.0\)"):
        sites.load_image_map(tmp_path / "x.png", 0.1, threshold=1.0)

import json

import numpy as np
import pytest

from stewart_dnn import Geometry, leg_lengths


def test_paper_geometry_as_listed():
    g = Geometry.paper()
    # Errata 4: the b'_i lie on radius 0.75 m, not the stated 1.0 m; base points are paired.
    np.testing.assert_allclose(np.linalg.norm(g.platform_points, axis=1), 0.75, atol=1e-4)
    np.testing.assert_allclose(np.linalg.norm(g.base_points, axis=1), 0.75, atol=1e-4)
    for i in range(3):
        np.testing.assert_array_equal(g.base_points[i], g.base_points[i + 3])
    assert g.platform_points[0].tolist() == [0.7386, 0.1302, 0.0]


def test_symmetric_angles():
    g = Geometry.symmetric(1.0, 0.5, 20.0, 30.0)
    ang_a = np.rad2deg(np.arctan2(g.base_points[:, 1], g.base_points[:, 0]))
    ang_b = np.rad2deg(np.arctan2(g.platform_points[:, 1], g.platform_points[:, 0]))
    np.testing.assert_allclose(ang_a, [-10, 10, 110, 130, -130, -110], atol=1e-12)
    np.testing.assert_allclose(ang_b, [-45, 45, 75, 165, -165, -75], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(g.platform_points, axis=1), 0.5)


def test_default_home_height_is_mid_stroke():
    g = Geometry.symmetric(0.5, 0.3, 20, 30, stroke=(0.4, 0.8))
    assert np.mean(leg_lengths(g, g.home())) == pytest.approx(0.6, abs=1e-9)
    assert g.within_stroke(leg_lengths(g, g.home()))
    assert not g.within_stroke(np.full(6, 0.9))


@pytest.mark.parametrize("suffix", [".toml", ".json"])
def test_save_load_round_trip(tmp_path, suffix):
    g = Geometry.symmetric(0.5, 0.3, 20, 30, stroke=(0.4, 0.8), name="mine")
    path = tmp_path / f"g{suffix}"
    g.save(path)
    h = Geometry.load(path)
    np.testing.assert_array_equal(h.base_points, g.base_points)
    np.testing.assert_array_equal(h.platform_points, g.platform_points)
    assert h.stroke == g.stroke and h.name == "mine" and h.home_height == g.home_height


def test_load_errors_name_the_key(tmp_path):
    g = Geometry.paper().to_dict()
    bad = dict(g, colour="red")
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(bad))
    with pytest.raises(ValueError, match="unknown key 'colour'"):
        Geometry.load(p)
    bad = dict(g, base_points=g["base_points"][:5])
    p.write_text(json.dumps(bad))
    with pytest.raises(ValueError, match=r"base_points: expected shape \(6, 3\)"):
        Geometry.load(p)
    del g["platform_points"]
    p.write_text(json.dumps(g))
    with pytest.raises(ValueError, match="missing key 'platform_points'"):
        Geometry.load(p)
    t = tmp_path / "bad.toml"
    t.write_text('name = "x"\nbase_points = 3\nplatform_points = 3\n')
    with pytest.raises(ValueError, match="base_points"):
        Geometry.load(t)
    y = tmp_path / "g.yaml"
    y.write_text("")
    with pytest.raises(ValueError, match=".toml or .json"):
        Geometry.load(y)


def _pts():
    g = Geometry.paper()
    return np.array(g.base_points), np.array(g.platform_points)


@pytest.mark.parametrize(
    "mutate, match",
    [
        (lambda a, b: (a[:5], b), "base_points: expected shape"),
        (lambda a, b: (a, np.where(np.isnan(b), 0, np.nan)), "platform_points: contains NaN"),
        (lambda a, b: (a, np.outer(np.arange(6), [1.0, 2.0, 0.0])), "platform_points: all six"),
        (lambda a, b: (np.outer(np.arange(6), [1.0, 0.0, 0.0]), b), "base_points: all six"),
        (lambda a, b: (a, np.vstack([b[:3], b[0:1], b[4:]])), "legs 0 and 3 are the same leg"),
    ],
)
def test_invalid_geometry(mutate, match):
    a, b = mutate(*_pts())
    with pytest.raises(ValueError, match=match):
        Geometry(a, b)


@pytest.mark.parametrize("stroke", [(0.8, 0.4), (0.0, 1.0), (-1.0, 1.0), (np.nan, 1.0), (1.0,)])
def test_invalid_stroke(stroke):
    a, b = _pts()
    with pytest.raises(ValueError, match="stroke"):
        Geometry(a, b, stroke=stroke)


def test_singular_layout_rejected():
    # Platform points straight above the base points: all legs vertical, so a horizontal
    # translation changes no leg length; the Jacobian has rank 3 at home.
    a = np.array(Geometry.symmetric(0.5, 0.3, 20, 30).base_points)
    with pytest.raises(ValueError, match="singular"):
        Geometry(a, a.copy(), home_height=1.0)


def test_invalid_symmetric_parameters():
    with pytest.raises(ValueError, match="base_radius"):
        Geometry.symmetric(-1, 0.5, 20, 20)
    with pytest.raises(ValueError, match="platform_spread_deg"):
        Geometry.symmetric(1, 0.5, 20, 130)


def test_size_and_length_unit():
    g = Geometry.paper()
    assert g.size == pytest.approx(0.75, abs=1e-4) and g.length_unit == 1.0
    mm = Geometry(1000 * g.base_points, 1000 * g.platform_points, home_height=1000.0)
    assert mm.size == pytest.approx(1000 * g.size) and mm.length_unit == 1000.0
    assert Geometry.symmetric(0.5, 0.3, 20, 30).length_unit == 1.0  # 0.32..3.2: metres
    assert Geometry.symmetric(0.2, 0.1, 20, 30).length_unit == 0.1


@pytest.mark.parametrize("s", [1e-10, 1e4])
def test_layout_checks_are_in_the_geometry_s_own_unit(s):
    # collinear points, repeated legs and zero legs are judged relative to the size, so the
    # paper's platform at any scale is a platform (1e-10: its points 1e-10 apart)
    g = Geometry.paper()
    small = Geometry(s * g.base_points, s * g.platform_points, home_height=s,
                     stroke=(0.9 * s, 1.5 * s))
    assert small.length_unit == pytest.approx(s)
    assert small.home_height == s
    a, b = s * g.base_points.copy(), s * g.platform_points.copy()
    a[1], b[1] = a[0] + 1e-10 * s, b[0]  # leg 1 is leg 0, up to round-off of the rig
    with pytest.raises(ValueError, match="legs 0 and 1 are the same leg"):
        Geometry(a, b, home_height=s)
    line = np.outer(np.arange(6.0), [s, 0, 0]) + [0, 1e-12 * s, 0]
    with pytest.raises(ValueError, match="collinear"):
        Geometry(line, g.platform_points * s, home_height=s)
    # a stroke's default home height, found by bisection from the base plane up
    mid = Geometry(s * g.base_points, s * g.platform_points, stroke=(1.1 * s, 1.3 * s))
    assert np.mean(leg_lengths(mid, mid.home())) == pytest.approx(1.2 * s, rel=1e-9)


def test_each_rig_has_its_own_default_speed_and_unit():
    from stewart_dnn.actuation import HOBBY_SERVO_SPEED, PAPER_LEG_SPEED

    assert HOBBY_SERVO_SPEED == pytest.approx(10.471975511965976, rel=1e-15)
    assert (Geometry.paper().default_speed, Geometry.paper().speed_unit) == \
        (PAPER_LEG_SPEED, "m/s")
    assert (Geometry.hobby().default_speed, Geometry.hobby().speed_unit) == \
        (HOBBY_SERVO_SPEED, "rad/s")
    mm = Geometry(Geometry.paper().base_points * 1000, Geometry.paper().platform_points * 1000)
    assert mm.default_speed == 250.0  # the paper's legs in the rig's own unit


@pytest.mark.parametrize("suffix", [".toml", ".json"])
def test_to_text_and_from_text_round_trip(suffix):
    g = Geometry.hobby()
    back = Geometry.from_text(g.to_text(suffix), suffix, "here")
    assert back.to_dict() == g.to_dict()
    with pytest.raises(ValueError, match="here: not valid"):
        Geometry.from_text("[", suffix, "here")

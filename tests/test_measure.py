import numpy as np
import pytest
from solids import cone_frustum, cylinder_cup, hemisphere_bowl, keep_faces, rigid

from core.axis import Axis
from core.measure import fit_rim_circle, measure, section_figures, volume_unit
from devtools.synthetic import make_pot

FAST = dict(refits=1, n_samples=30_000)


def value(result, name):
    return result.figures[name].value


@pytest.mark.parametrize("make", [cylinder_cup, cone_frustum, hemisphere_bowl])
def test_exact_solids_in_a_random_pose_give_their_closed_form_figures(make):
    solid = make(n_theta=96)
    V, axis, _ = rigid(solid.V, solid.axis, rng=11)
    result = measure(V, solid.F, axis, units="m", rng=0, **FAST)
    truth = solid.truth
    assert result.parts == ["rim", "body", "base"]
    assert value(result, "height") == pytest.approx(truth["height"], rel=0.01)
    for name in ("rim_diameter_outer", "rim_diameter_inner", "max_diameter"):
        assert value(result, name) == pytest.approx(truth[name], rel=0.01), name
    # A curved bottom makes the base band's widest radius steep: 3 %.
    assert value(result, "base_diameter") == pytest.approx(truth["base_diameter"], rel=0.03)
    if "wall_thickness" in truth:
        assert value(result, "wall_thickness_median") == pytest.approx(
            truth["wall_thickness"], rel=0.05)
    # Litres from cubic metres.
    assert value(result, "capacity") == pytest.approx(1000 * truth["capacity"], rel=0.02)
    assert value(result, "material_volume") == pytest.approx(
        1000 * truth["material_volume"], rel=0.03)
    assert result.figures["capacity"].unit == "l"
    assert value(result, "rim_eve") == pytest.approx(1.0, abs=0.01)
    assert value(result, "base_eve") == pytest.approx(1.0, abs=0.01)
    assert "neck_diameter" not in result.figures
    assert "neck" in result.reasons["neck_diameter"]
    # Every +/- is positive and the truth lies within a few of them.
    for name, figure in result.figures.items():
        assert figure.plusminus > 0, name
    assert abs(value(result, "rim_diameter_outer") - truth["rim_diameter_outer"]) \
        <= 3 * result.figures["rim_diameter_outer"].plusminus
    # The upright transform puts the base at z = 0 and the rim at the top.
    A = result.orientation.upright
    U = V @ A[:3, :3].T + A[:3, 3]
    assert U[:, 2].min() == pytest.approx(0.0, abs=1e-9)
    assert U[:, 2].max() == pytest.approx(truth["height"], rel=1e-9)


def test_half_a_cup_has_half_the_rim_and_base_and_its_whole_capacity():
    cup = cylinder_cup(n_theta=128)
    C = cup.V[cup.F].mean(axis=1)
    V, F = keep_faces(cup.V, cup.F, C[:, 0] > 0)
    result = measure(V, F, cup.axis, units="m", rng=1, **FAST)
    assert value(result, "rim_eve") == pytest.approx(0.5, abs=0.02)
    assert value(result, "base_eve") == pytest.approx(0.5, abs=0.02)
    assert value(result, "rim_diameter_outer") == pytest.approx(1.0, rel=0.01)
    assert value(result, "capacity") == pytest.approx(1000 * cup.truth["capacity"], rel=0.02)


def test_a_rim_sherd_has_no_base_capacity_or_base_diameter_and_says_why():
    cone = cone_frustum(n_theta=160)
    C = cone.V[cone.F].mean(axis=1)
    theta = np.arctan2(C[:, 2], C[:, 0])
    V, F = keep_faces(cone.V, cone.F, (np.abs(theta) < np.pi / 4) & (C[:, 1] > 0.4))
    result = measure(V, F, cone.axis, units="m", rng=2, **FAST)
    assert result.parts[0] == "rim" and "base" not in result.parts
    assert result.figures.get("base_diameter") is None and "no base" in result.reasons[
        "base_diameter"]
    assert result.figures.get("capacity") is None and "incomplete" in result.reasons["capacity"]
    assert result.figures.get("material_volume") is None
    assert value(result, "rim_eve") == pytest.approx(0.25, abs=0.02)
    assert value(result, "base_eve") == 0.0
    assert value(result, "rim_diameter_outer") == pytest.approx(
        cone.truth["rim_diameter_outer"], rel=0.02)
    assert value(result, "height") == pytest.approx(0.4, rel=0.02)
    assert result.to_json()["height"]["whole_vessel"] is False
    doc = result.to_json()
    assert doc["capacity"] is None and doc["base_diameter"] is None
    # Cut level, the break is as even as the rim: the wider end (the opening) is up.
    assert doc["orientation"]["decided_by"] == "opening"


def test_a_vase_has_a_neck_below_its_rim():
    pot = make_pot("vase", rng=5, n_vertices=8000)
    result = measure(pot.V, pot.F, pot.axis, rng=0, **FAST)
    assert result.parts == ["rim", "neck", "body", "base"]
    neck = result.figures["neck_diameter"]
    assert neck.value < value(result, "rim_diameter_outer") < value(result, "max_diameter")
    assert result.figures["max_diameter"].extra["height"] < neck.extra["height"] < value(
        result, "height")


def test_the_figures_of_a_section_are_read_from_its_outline():
    # An open box section of a cylinder, read directly: every figure is exact.
    R, H, t = 2.0, 3.0, 0.25
    section = np.array([(0, 0), (R, 0), (R, H), (R - t, H), (R - t, t), (0, t)], float)
    values, reasons, neck = section_figures(section, t, rim=True, base=True)
    assert values["height"] == pytest.approx(H)
    assert values["rim_diameter_outer"] == pytest.approx(2 * R)
    assert values["rim_diameter_inner"] == pytest.approx(2 * (R - t))
    assert values["base_diameter"] == pytest.approx(2 * R)
    assert values["capacity"] == pytest.approx(np.pi * (R - t) ** 2 * (H - t), rel=1e-3)
    assert values["material_volume"] == pytest.approx(
        np.pi * R**2 * H - np.pi * (R - t) ** 2 * (H - t), rel=1e-9)
    assert values["wall_thickness_median"] == pytest.approx(t, rel=1e-3)
    assert values["wall_thickness_min"] == pytest.approx(t, rel=1e-3)
    assert not neck and "neck_diameter" not in values
    without_base, reasons, _ = section_figures(section, t, rim=True, base=False)
    assert "capacity" not in without_base and "base" in reasons["capacity"]


def test_units_name_the_volume_unit():
    assert volume_unit("mm") == ("l", pytest.approx(1e-6))
    assert volume_unit("cm") == ("l", pytest.approx(1e-3))
    assert volume_unit("in")[1] == pytest.approx(0.0254**3 * 1000)
    assert volume_unit("px") == ("px^3", 1.0)


def test_same_seed_same_figures_and_bad_input_is_refused():
    cup = cylinder_cup(n_theta=48, step=0.04)
    a = measure(cup.V, cup.F, cup.axis, rng=4, refits=1, n_samples=10_000)
    b = measure(cup.V, cup.F, cup.axis, rng=4, refits=1, n_samples=10_000)
    assert a.to_json() == b.to_json()
    with pytest.raises(ValueError, match="Axis"):
        measure(cup.V, cup.F, {"direction": [0, 1, 0]}, refits=0)
    with pytest.raises(ValueError, match="support_mask"):
        measure(cup.V, cup.F, Axis([0, 1, 0], [0, 0, 0]), np.ones(5, bool), refits=0)
    with pytest.raises(ValueError, match="units"):
        measure(cup.V, cup.F, cup.axis, units=" ", refits=0)


def test_scan_noise_does_not_thicken_the_wall():
    import igl

    cup = cylinder_cup(n_theta=128)
    rng = np.random.default_rng(0)
    normals = np.nan_to_num(igl.per_vertex_normals(cup.V, cup.F))
    sigma = 0.1 * igl.avg_edge_length(cup.V, cup.F)  # 3.5 % of the wall thickness
    V = cup.V + rng.normal(0, sigma, len(cup.V))[:, None] * normals
    result = measure(V, cup.F, cup.axis, units="m", rng=0, refits=0, n_samples=60_000)
    assert any("inward" in note for note in result.notes)
    assert value(result, "wall_thickness_median") == pytest.approx(cup.truth["wall_thickness"],
                                                                   rel=0.03)
    assert value(result, "material_volume") == pytest.approx(
        1000 * cup.truth["material_volume"], rel=0.03)
    assert value(result, "rim_diameter_outer") == pytest.approx(1.0, rel=0.01)


def test_a_rim_sherd_about_an_axis_that_is_off_still_gets_its_rim_diameter_from_the_arc():
    # A quarter of the rim, measured about an axis moved 1 % of the rim radius towards the
    # sherd: read about that axis, the rim would come out 1 % narrow.
    cone = cone_frustum(n_theta=160)
    C = cone.V[cone.F].mean(axis=1)
    theta = np.arctan2(C[:, 2], C[:, 0])
    V, F = keep_faces(cone.V, cone.F, (np.abs(theta) < np.pi / 4) & (C[:, 1] > 0.4))
    off_axis = Axis([0.0, 1.0, 0.0], [0.006, 0.0, 0.0])
    result = measure(V, F, off_axis, units="m", rng=3, **FAST)
    for name in ("rim_diameter_outer", "rim_diameter_inner"):
        figure, true = result.figures[name], cone.truth[name]
        assert figure.value == pytest.approx(true, rel=0.003), name
        # The arc's own fit gives a +/- that holds the truth without swamping the figure.
        assert abs(figure.value - true) <= figure.plusminus < 0.01 * true, name


def test_the_rim_arc_fit_reports_the_spread_its_radius_really_has():
    # Independent noisy points on a quarter of a cylinder's outer rim band: over many noise
    # draws the fitted radius spreads as far as the fit's own sd says, and is unbiased.
    R, wall, sigma = 1.0, 0.05, 0.002
    section = np.array([(R - wall, 0.0), (R, 0.0), (R, 1.0), (R - wall, 1.0)])
    rng = np.random.default_rng(7)
    radii, sds = [], []
    for _ in range(40):
        phi = rng.uniform(-np.pi / 4, np.pi / 4, 400)
        z = rng.uniform(1.0 - wall, 1.0, 400)
        rho = R + rng.normal(0.0, sigma, 400)
        P = np.stack([rho * np.cos(phi), rho * np.sin(phi), z], axis=1)
        N = np.stack([np.cos(phi), np.sin(phi), np.zeros(400)], axis=1)
        radius, sd = fit_rim_circle(P, N, section, 1.0, wall, "outer", 400)
        radii.append(radius)
        sds.append(sd)
    spread = np.std(radii, ddof=1)
    assert 0.7 < spread / np.median(sds) < 1.4
    assert abs(np.mean(radii) - R) < 3 * spread / np.sqrt(len(radii))
    # On a quarter circle the radius is far less certain than each point.
    assert np.median(sds) > 3 * sigma / np.sqrt(400)

import xml.etree.ElementTree as ET

import numpy as np
import pytest
from vessels import vase_mesh

from core.profile import extract_profile
from core.profile_svg import exterior_outline, nice_length, profile_svg, write_profile_svg

SVG = "{http://www.w3.org/2000/svg}"


@pytest.fixture(scope="module")
def profile():
    V, F, axis, _ = vase_mesh(rng=7, segments=80)
    return extract_profile(V, F, axis, rng=0, n_samples=50_000)


def path_points(d):
    coords = [c for c in d.replace("M", " ").replace("L", " ").replace("Z", " ").split()]
    return np.array([[float(v) for v in c.split(",")] for c in coords])


def test_drawing_is_well_formed_with_axis_section_exterior_and_scale(profile, tmp_path):
    text = profile_svg(profile, units="cm", title="Vase <No. 7> & co")
    root = ET.fromstring(text)
    assert root.tag == SVG + "svg"
    by_id = {e.get("id"): e for e in root.iter() if e.get("id")}
    assert {"axis", "section", "exterior", "scale-bar", "title"} <= set(by_id)
    assert by_id["title"].text == "Vase <No. 7> & co"
    axis = by_id["axis"]
    assert axis.get("stroke-dasharray")  # dash-dot
    x_axis = float(axis.get("x1"))
    assert float(axis.get("x2")) == x_axis
    section = path_points(by_id["section"].get("d"))
    exterior = path_points(by_id["exterior"].get("d"))
    assert by_id["section"].get("fill") == "black"
    # Section on the right of the axis, exterior outline on the left.
    assert (section[:, 0] >= x_axis - 1e-6).all()
    assert (exterior[:, 0] <= x_axis + 1e-6).all()
    # The exterior outline mirrors the section's widest extent.
    assert x_axis - exterior[:, 0].min() == pytest.approx(section[:, 0].max() - x_axis, rel=0.02)
    label = "".join(by_id["scale-bar"].itertext())
    assert label.endswith(" cm")
    # The bar's drawn length matches its label at the drawing's scale.
    bar = next(by_id["scale-bar"].iter(SVG + "line"))
    bar_length = float(bar.get("x2")) - float(bar.get("x1"))
    scale = (section[:, 0].max() - x_axis) / profile.polygon[:, 0].max()
    assert bar_length / scale == pytest.approx(float(label.split()[0]), rel=0.01)

    out = tmp_path / "profile.svg"
    write_profile_svg(out, profile, units="cm")
    ET.parse(out)


def test_exterior_outline_is_the_largest_radius_per_height():
    square_ring = np.array([[1.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0]])
    outline = exterior_outline(square_ring, n_heights=11)
    np.testing.assert_allclose(outline[:, 0], 2.0)
    assert outline[0, 1] == pytest.approx(0.0, abs=1e-6)
    assert outline[-1, 1] == pytest.approx(1.0)


def test_nice_lengths():
    assert nice_length(7.3) == 5
    assert nice_length(0.031) == pytest.approx(0.02)
    assert nice_length(100) == 100


def test_rejects_what_is_not_a_profile():
    with pytest.raises(ValueError):
        profile_svg(np.zeros((4, 2)))

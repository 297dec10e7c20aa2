"""The frame label gives the paper's packing fraction only where it is one (never above 1)."""

from taichigran.render.overlay import frame_label


def test_the_label_names_its_definition_and_leaves_out_what_is_no_packing_fraction():
    assert frame_label(0.1, 0.6012) == "t = 0.1000 s   φ = 0.6012 (centres' box)"
    assert frame_label(0.1, 754113.0) == "t = 0.1000 s"  # overlapping spheres
    assert frame_label(float("nan"), float("nan"), "x") == "x"

"""Which packing fractions are reported, and how: a value above 1 is no packing fraction ("not a
packing: overlapping spheres" where the spheres overlap, which their surfaces' box proves), NaN
keeps its reason, and the report names every definition, the box-independent core first."""

import math

import numpy as np

from taichigran.model.packing import (
    DESCRIPTIONS, EXCEEDS_ITS_VOLUME, OVERLAPPING, REPORT_ORDER, UNDEFINED_REASONS, packing_fractions,
    report_text, undefined_reason,
)

D = 140e-6


def cubic_layers(n: int, layers: int) -> np.ndarray:
    """n x n x layers spheres of diameter D on a simple cubic lattice of spacing D (touching)."""
    g = np.arange(n) * D + D / 2
    z = np.arange(layers) * D + D / 2
    return np.array([(x, y, h) for h in z for y in g for x in g])


def test_overlapping_walkers_are_not_a_packing():
    rng = np.random.default_rng(3)
    walkers = 1e-3 + 0.2 * D * rng.standard_normal((200, 3))  # 200 spheres within about a diameter
    pf = packing_fractions(walkers, np.full(200, D / 2))
    assert pf.centers[0] > 10 and pf.surfaces[0] > 1  # the raw ratios: no packing
    for d in ("centers", "surfaces", "bulk"):
        assert undefined_reason(d, getattr(pf, d)[0], pf.surfaces[0]) == OVERLAPPING == "not a packing: overlapping spheres"
    text = report_text({d: getattr(pf, d)[0] for d in REPORT_ORDER})
    assert "centers undefined (not a packing: overlapping spheres)" in text
    assert not any(f"{d} {getattr(pf, d)[0]:.4f}" in text for d in ("centers", "surfaces", "bulk"))


def test_a_centres_box_above_one_without_overlap_gets_its_own_reason():
    """Two touching layers: the centres' box (one diameter high) is smaller than the spheres it
    bounds, so ``centers`` exceeds 1, while the surfaces' box holds them at pi/6."""
    pos = cubic_layers(10, 2)
    pf = packing_fractions(pos, np.full(len(pos), D / 2))
    assert math.isclose(pf.centers[0], np.pi / 6 * 200 / 81, rel_tol=1e-12) and pf.centers[0] > 1
    assert math.isclose(pf.surfaces[0], np.pi / 6, rel_tol=1e-12)
    assert undefined_reason("centers", pf.centers[0], pf.surfaces[0]) == EXCEEDS_ITS_VOLUME
    assert undefined_reason("centers", pf.centers[0]) == EXCEEDS_ITS_VOLUME  # the surfaces unknown: not proved
    assert undefined_reason("surfaces", pf.surfaces[0]) is None


def test_defined_values_and_nan():
    assert undefined_reason("core", 0.64) is None and undefined_reason("bulk", 1.0) is None
    for d in REPORT_ORDER:
        assert undefined_reason(d, float("nan")) == UNDEFINED_REASONS[d]


def test_the_report_leads_with_core_and_names_each_definition():
    text = report_text({"centers": 0.75104, "surfaces": 0.5712, "bulk": 0.6190, "core": float("nan")})
    assert text == (f"core undefined ({UNDEFINED_REASONS['core']}), bulk 0.6190 ({DESCRIPTIONS['bulk']}), "
                    f"centers 0.7510 ({DESCRIPTIONS['centers']}), surfaces 0.5712 ({DESCRIPTIONS['surfaces']})")
    assert report_text({"core": 0.63}) == "core 0.6300 (box-independent: a central region 3 d from every boundary)"

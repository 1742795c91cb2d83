"""The maps of a sweep as a reader compares them: one colour range for every law of a map,
and the settled window the points actually used."""

import math

import numpy as np
from pkg_bringup.sweep import Axis, Spec

from pkg_bringup import sweep_report

SPEC = Spec(("slotine_li", "fpt_svd"), (Axis.parse("plant:friction_scale=0:2:3"),
                                        Axis.parse("disturbance:amplitude_scale=0:2:3")),
            "friction_disturbance", 5.0, 5.0, 1.0)


def rows() -> list[dict]:
    """Slotine-Li's errors 100x FPT/SVD's, one Slotine-Li point diverged."""
    out = []
    for law, scale in (("slotine_li", 1e-2), ("fpt_svd", 1e-4)):
        for i, f in enumerate((0.0, 1.0, 2.0)):
            for j, d in enumerate((0.0, 1.0, 2.0)):
                diverged = law == "slotine_li" and i == j == 2
                out.append({"law": law, "plant:friction_scale": f,
                            "disturbance:amplitude_scale": d, "rms_1": scale * (1 + i + j),
                            "diverged": diverged, "diverged_at": 3.0 if diverged else None,
                            "settled_from_s": 2.4995})
    return out


def test_every_law_of_a_map_has_the_same_colour_range(tmp_path, monkeypatch):
    seen = []
    original = sweep_report._heatmap

    def spy(ax, table, *args, limits=None, **kwargs):
        seen.append((args[-1] if args else "", limits))
        return original(ax, table, *args, limits=limits, **kwargs)

    monkeypatch.setattr(sweep_report, "_heatmap", spy)
    made = sweep_report.maps(rows(), SPEC, tmp_path)
    laws = [limits for _, limits in seen[:2]]
    assert laws[0] == laws[1] is not None  # one range for both laws
    low, high = laws[0]
    assert math.isclose(low, np.log10(1e-4)) and math.isclose(high, np.log10(4e-2))
    assert all(p.stat().st_size > 1000 for p in made)


def test_the_report_states_the_settled_window_the_points_used(tmp_path):
    report = sweep_report.write_report(rows(), SPEC, tmp_path, "scripts/sweep.sh ...")
    text = report.read_text()
    assert "settled window t ≥ 2.4995 s (the last half" in text
    assert "t ≥ 5.0 s" not in text and "t ≥ 5 s" not in text

"""The plots engineers open: ``freqmap filter --plot`` shades flagged samples, ``freqmap linearize --plot``
draws the cylinders and states the mode-shape scale (issue 14, "Outputs an engineer opens")."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from freqmap.cli.control import SHADED_FLAGS, flag_spans
from freqmap.paths import DATA_DIR, REFERENCE_DIR
from freqmap.report.spatial_plot import MODE_SHAPE_FRACTION

FREQMAP = Path(sys.executable).parent / "freqmap"
LOG = DATA_DIR / "examples" / "tj71f72_step_log.csv"


def _close(spans, expected, tol):
    """Same number of spans, each end within ``tol`` [s]."""
    return len(spans) == len(expected) and np.allclose(np.reshape(spans, (-1, 2)), np.reshape(expected, (-1, 2)),
                                                          rtol=0, atol=tol)


def _run(*args):
    return subprocess.run([str(FREQMAP), *map(str, args)], capture_output=True, text=True)


def test_flag_spans_on_a_synthetic_frame():
    """Runs of flagged samples become spans t_i - h/2 .. t_j + h/2 (h = 0.1 s), a lone sample one h wide."""
    t = np.arange(10) * 0.1
    out = pd.DataFrame({"time_s": t,
                        "clamped": [0, 1, 1, 0, 0, 0, 0, 0, 1, 1],
                        "holding": [0, 0, 0, 0, 1, 0, 0, 0, 0, 0],
                        "bad_sample": [0] * 10}).astype({c: bool for c in SHADED_FLAGS})
    s = flag_spans(out)
    assert _close(s["clamped"], [(0.05, 0.25), (0.75, 0.95)], 1e-12)
    assert _close(s["holding"], [(0.35, 0.45)], 1e-12)
    assert s["bad_sample"] == []
    assert flag_spans(out.drop(columns="holding"))["holding"] == []  # a missing column shades nothing


def test_filter_plot_with_clamped_held_and_bad_samples(tmp_path):
    coeffs = tmp_path / "c.json"
    r = _run("fit", REFERENCE_DIR / "thesis_appendix_a.csv", "--crane", "tj71f72", "-o", coeffs)
    assert r.returncode == 0, r.stderr
    df = pd.read_csv(LOG)
    df["extension_m"] = df["extension_m"].astype(float)
    df.loc[1200, "lift_stroke_m"] = 5.0  # a glitch: bad sample, held
    df.loc[2000:2100, "extension_m"] = 0.05  # just outside the box [0, 0] m: clamped
    log, csv, png = tmp_path / "g.csv", tmp_path / "o.csv", tmp_path / "o.png"
    df.to_csv(log, index=False)
    # the thesis's estimator holds during the swing (Figure 4.9); the default one holds only where the lever vanishes
    r = _run("filter", coeffs, log, "-o", csv, "--plot", png, "--on-bad-sample", "hold", "--estimator", "thesis")
    assert r.returncode == 0, r.stderr
    assert png.stat().st_size > 10_000
    spans = flag_spans(pd.read_csv(csv))
    h = float(np.median(np.diff(df.time_s)))  # the log's sample time [s]
    assert _close(spans["bad_sample"], [(df.time_s[1200] - h / 2, df.time_s[1200] + h / 2)], 1e-9)
    assert _close(spans["clamped"], [(df.time_s[2000] - h / 2, df.time_s[2100] + h / 2)], 1e-9)
    assert spans["holding"]  # the example step test makes the estimator hold during the swing


def test_linearize_plot_draws_the_cylinders_at_the_kinematics_pins_and_states_the_scale(tmp_path):
    """The drawn cylinder ends are J6-J7 and J9-J10 of freqmap.variants.kinematics.pose (1e-9 m); the legend
    states the tip displacement the mode shape is drawn with, and it is MODE_SHAPE_FRACTION of the extent or less."""
    from freqmap.cli.model import _plot
    from freqmap.model import CraneModel, Fidelity, OperatingPoint, linearize_model
    from freqmap.report.spatial_plot import CYLINDER_JOINTS
    from freqmap.variants import kinematics, load_crane

    c = load_crane("tj71f72")
    model = CraneModel(c, Fidelity(), OperatingPoint(0.45, 0.35, 0.0, 300.0))
    r = linearize_model(model, n_modes=3)
    png = tmp_path / "in_process.png"
    drawn = _plot(r, model, png)
    assert png.stat().st_size > 10_000
    p = kinematics.pose(c, 0.45, 0.35, 0.0)
    assert set(drawn) == set(CYLINDER_JOINTS) == {"lift_cylinder", "jib_cylinder"}
    for name, (a, b) in CYLINDER_JOINTS.items():
        assert np.abs(drawn[name] - np.array([getattr(p, a), getattr(p, b)])).max() <= 1e-9, name
    # the lift cylinder's pin on the pillar is the variant's J6, independent of the pose
    assert np.abs(drawn["lift_cylinder"][0] - np.array(c.pillar.lift_cylinder_pin_m)).max() <= 1e-9

    out = tmp_path / "cli.png"
    r = _run("linearize", "--crane", "tj71f72", "--lift-stroke", 0.45, "--jib-stroke", 0.35, "--mass", 300, "--plot", out)
    assert r.returncode == 0, r.stderr
    assert out.stat().st_size > 10_000


def test_linearize_plot_legend_states_the_mode_shape_scale(tmp_path, monkeypatch):
    """The legend says 'mode shape x <d> m at the tip' with d the drawn tip displacement (0 < d <= 0.1 extent)."""
    import re

    from freqmap.cli import model as cli_model
    from freqmap.model import CraneModel, Fidelity, OperatingPoint, linearize_model
    from freqmap.report.plotting import pyplot
    from freqmap.variants import load_crane

    plt = pyplot()
    texts = []
    monkeypatch.setattr(plt, "close", lambda fig: texts.extend(t.get_text() for t in fig.axes[0].get_legend().texts))
    c = load_crane("tj71f72")
    model = CraneModel(c, Fidelity(), OperatingPoint(0.45, 0.35, 0.0, 300.0))
    cli_model._plot(linearize_model(model, n_modes=3), model, tmp_path / "p.png")
    m = [re.search(r"mode shape x ([0-9.]+) m at the tip", t) for t in texts]
    d = [float(x[1]) for x in m if x]
    assert len(d) == 1, texts
    extent = max(np.ptp(np.vstack(list(model.node_positions().values()))[:, i]) for i in (0, 1))
    assert 0.0 < d[0] <= MODE_SHAPE_FRACTION * extent + 0.005, (d, extent)

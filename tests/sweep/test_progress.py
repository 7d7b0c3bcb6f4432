"""Progress when stderr is not a terminal: a plain line about every interval (done of total, rate, ETA); a
resumed finished run shows no NaN rate."""

from __future__ import annotations

import io
import json
import subprocess
import sys
from pathlib import Path

import pytest
from _sweep_cases import small_doc

from freqmap.sweep import parse_spec, run_sweep
from freqmap.sweep.progress import PlainProgress, make_progress

FREQMAP = str(Path(sys.executable).parent / "freqmap")


class FakeClock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_plain_lines_every_interval_with_rate_and_eta_from_a_fake_clock():
    clock, out = FakeClock(), io.StringIO()
    p = PlainProgress("sweep demo", 300, interval_s=10.0, clock=clock, stream=out)
    clock.t += 4.0
    p.advance(40, {"ok": 40})  # 4 s < 10 s: no line yet
    assert out.getvalue() == ""
    clock.t += 6.0
    p.advance(60, {"ok": 100})  # 10 s: 100 points -> 10 points/s, 200 to go -> ETA 20 s
    assert out.getvalue().splitlines() == ["sweep demo: 100/300 points (33 %), 10 points/s, ETA 20 s; ok 100"]
    clock.t += 5.0
    p.advance(50, {"ok": 150})
    assert len(out.getvalue().splitlines()) == 1
    clock.t += 5.0
    p.advance(150, {"ok": 300})
    p.close()  # the last line was just printed: not repeated
    lines = out.getvalue().splitlines()
    assert lines[-1] == "sweep demo: 300/300 points (100 %), 15 points/s, ETA 0 s; ok 300" and len(lines) == 2


def test_a_non_terminal_stream_gets_plain_lines():
    assert isinstance(make_progress(True, "x", 10, stream=io.StringIO()), PlainProgress)


def test_sweep_prints_plain_progress_to_a_non_terminal_stderr(tmp_path, capsys):
    spec = parse_spec(small_doc())
    run_sweep(spec, out_dir=tmp_path, workers=1, progress=True, progress_interval_s=0.0)
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("sweep tj71f72")]
    assert len(lines) >= 2 and lines[-1].startswith("sweep tj71f72: 60/60 points (100 %)")
    assert all("points/s" in ln and "ETA" in ln for ln in lines) and not any("nan" in ln for ln in lines)


@pytest.mark.slow
def test_resume_of_a_finished_run_shows_no_nan(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text('crane = "tj71f72"\n[model]\nevaluator = "analytic"\n[output]\nout_dir = "o"\n', encoding="utf-8")
    for extra in ([], ["--resume"]):
        r = subprocess.run([FREQMAP, "sweep", str(spec), "--workers", "1", *extra], capture_output=True, text=True,
                           timeout=60, cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        assert "nan" not in (r.stdout + r.stderr).lower()
    r = subprocess.run([FREQMAP, "sweep", str(spec), "--workers", "1", "--resume", "--json"], capture_output=True,
                       text=True, timeout=60, cwd=tmp_path)
    d = json.loads(r.stdout)
    assert d["computed_chunks"] == 0 and d["points_per_s"] is None

"""summary.json and summary.md of a simulate run: the metrics per controller, as % of the baseline, and the
side-by-side with the thesis's Tables 4.1 and 4.2 (``data/reference/thesis_chapter4_results.csv``).

Which crane the thesis's figures are from: Table 4.1 is the PATU 655 simulation and laboratory drive
(section 4.2: "the adaptive filter was tested using a PATU 655 crane in the simulator and on the real crane"),
Table 4.2 the TJ71F100 field step tests (section 4.5.1). A TJ71F72 scenario compares *directions*
(which controller is lower), not the values.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

from freqmap.paths import REFERENCE_DIR
from freqmap.simulate.controllers import ControllerSpec

__all__ = ["CHAPTER4_CSV", "CYCLE_COLUMNS", "METRIC_COLUMNS", "PERCENT_OF_BASELINE", "controller_rows", "render_markdown",
           "thesis_comparison"]

CHAPTER4_CSV = REFERENCE_DIR / "thesis_chapter4_results.csv"
#: Metrics also given as % of the baseline controller (Table 4.2's "ramp = 100").
PERCENT_OF_BASELINE = ("lift_pressure_vibration_rms_pa", "lift_pressure_rms_pa", "tip_acceleration_rms_m_s2")
#: (key, heading) of the markdown table.
METRIC_COLUMNS = (
    ("lift_pressure_vibration_rms_pa", "p_A vibration RMS [kPa]", 1e-3),
    ("lift_pressure_vibration_rms_pa_pct", "% of base", 1.0),
    ("lift_pressure_rms_pa_pct", "p_A RMS % (unfiltered)", 1.0),
    ("tip_acceleration_rms_m_s2", "tip acc. RMS [m/s^2]", 1.0),
    ("tip_acceleration_rms_m_s2_pct", "% of base", 1.0),
    ("residual_lift_pressure_pp_pa", "residual p_A p-p [kPa]", 1e-3),
    ("residual_tip_pp_m", "residual tip p-p [mm]", 1e3),
    ("pressure_settling_s", "p_A settling 5 % [s]", 1.0),
    ("tip_settling_s", "tip settling 5 % [s]", 1.0),
    ("time_to_95pct_stroke_s", "to 95 % stroke [s]", 1.0),
    ("peak_lift_valve_v", "peak valve [V]", 1.0),
)


def controller_rows(specs: tuple[ControllerSpec, ...], metrics: dict[str, dict], baseline: str) -> list[dict]:
    """One row per controller: name, label, the metrics and the ``*_pct`` of the baseline (None without it)."""
    base = metrics.get(baseline)
    rows = []
    for s in specs:
        m = dict(metrics[s.name])
        for k in PERCENT_OF_BASELINE:
            b = base[k] if base else math.nan
            m[k + "_pct"] = 100.0 * m[k] / b if base and b > 0.0 else math.nan
        rows.append({"controller": s.name, "label": s.label, **m})
    return rows


def _thesis() -> dict[tuple[str, str, str], float]:
    """(table, controller name, measure) -> value from the chapter-4 CSV."""
    out = {}
    with open(CHAPTER4_CSV, newline="", encoding="utf-8") as f:
        for r in csv.DictReader(f):
            if r["controller"].startswith("ramp"):
                name = "ramp0.4" if r["table"] == "4.2" else "ramp" + r["controller"].split()[1]
            else:
                g = float(r["semi_active_gain"] or 0)
                name = f"af{int(float(r['filter_tuning_pct']))}" + (f"+sa{int(g)}" if g else "")
            out[(r["table"], name, r["measure"])] = float(r["value"])
    return out


def _claim(text: str, thesis: bool, ours: bool | None, note: str = "") -> dict:
    return {"claim": text, "thesis": thesis, "simulation": ours,
            "match": None if ours is None else thesis == ours, "note": note}


def _lt(by: dict[str, dict], a: str, b: str, key: str) -> bool | None:
    if a not in by or b not in by:
        return None
    return bool(by[a][key] < by[b][key])


def thesis_comparison(rows: list[dict]) -> dict:
    """Tables 4.1 and 4.2 next to this run (values as % of the 0.4 s ramp) and the directions checked."""
    th = _thesis()
    by = {r["controller"]: r for r in rows}
    pct = "lift_pressure_vibration_rms_pa_pct"
    acc = "tip_acceleration_rms_m_s2_pct"
    t41, t42 = [], []
    ref41 = th[("4.1", "ramp0.4", "tip acceleration RMS (simulation)")]
    for name in ("af30", "ramp0.4", "ramp0.8"):
        sim = th[("4.1", name, "tip acceleration RMS (simulation)")]
        drive = th[("4.1", name, "tip acceleration RMS (test drive)")]
        t41.append({"controller": name, "thesis_simulation_rms": sim, "thesis_test_drive_rms": drive,
                    "thesis_simulation_pct": 100.0 * sim / ref41,
                    "simulated_tip_acceleration_rms_m_s2": by.get(name, {}).get("tip_acceleration_rms_m_s2"),
                    "simulated_pct": by.get(name, {}).get(acc)})
    for tuning in (20, 25, 30):
        for g in (0, 1, 2):
            name = f"af{tuning}" + (f"+sa{g}" if g else "")
            r = by.get(name, {})
            t42.append({"controller": name, "thesis_pressure_pct": th[("4.2", name, "lift pressure RMS (ramp = 100)")],
                        "thesis_stress_pct": th[("4.2", name, "stress RMS (ramp = 100)")],
                        "simulated_pressure_vibration_pct": r.get(pct),
                        "simulated_pressure_unfiltered_pct": r.get("lift_pressure_rms_pa_pct"),
                        "simulated_tip_acceleration_pct": r.get(acc)})
    claims = [
        _claim("adaptive 25 % below the 0.4 s ramp (pressure vibration)", True, _lt(by, "af25", "ramp0.4", pct)),
        _claim("adaptive 25 % below the 0.8 s ramp (pressure vibration)", True,
               _lt(by, "af25", "ramp0.8", "lift_pressure_vibration_rms_pa"),
               "the thesis's field tests had no 0.8 s ramp; Table 4.1 has af30 < ramp0.8"),
        _claim("Table 4.1: adaptive 30 % below the 0.8 s ramp (tip acceleration)", True,
               _lt(by, "af30", "ramp0.8", "tip_acceleration_rms_m_s2")),
        _claim("Table 4.1: 0.8 s ramp below the 0.4 s ramp (tip acceleration)", True,
               _lt(by, "ramp0.8", "ramp0.4", "tip_acceleration_rms_m_s2")),
        _claim("Table 4.2: 20 % below 25 % below 30 % (pressure)", True,
               None if _lt(by, "af20", "af25", pct) is None or _lt(by, "af25", "af30", pct) is None
               else bool(_lt(by, "af20", "af25", pct) and _lt(by, "af25", "af30", pct))),
        _claim("Table 4.2 (field): adaptive 30 % above the ramp (pressure, 113.3)", True,
               None if _lt(by, "ramp0.4", "af30", pct) is None else _lt(by, "ramp0.4", "af30", pct)),
    ]
    for tuning in (20, 25, 30):
        n0 = f"af{tuning}"
        for g in (1, 2):
            claims.append(_claim(f"Table 4.2: damping {g} below no damping at {tuning} % (pressure)", True,
                                 _lt(by, f"{n0}+sa{g}", n0, pct)))
        claims.append(_claim(f"Table 4.2: damping 2 below damping 1 at {tuning} % (pressure)", True,
                             _lt(by, f"{n0}+sa2", f"{n0}+sa1", pct)))
        a1, a2 = (_lt(by, f"{n0}+sa{g}", n0, "tip_acceleration_rms_m_s2") for g in (1, 2))
        claims.append(_claim(f"Table 4.2 stress: damping 1 and 2 below no damping at {tuning} % (here: tip "
                             "acceleration)", True, None if a1 is None or a2 is None else bool(a1 and a2),
                             "the thesis's stress of the lift boom against the simulated tip acceleration"))
    return {"table_4_1": t41, "table_4_2": t42, "directions": claims,
            "cranes": "Table 4.1: PATU 655 (simulation and laboratory drive), Table 4.2: TJ71F100 (field); this run: "
                      "see scenario.crane"}


def _cell(v, scale: float) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v * scale:.4g}"


def _table(head: list[str], body: list[list[str]]) -> list[str]:
    return ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)] + ["| " + " | ".join(r) + " |" for r in body]


#: (key, heading, scale) of the loading-cycle table.
CYCLE_COLUMNS = (("cycle_time_s", "cycle time [s]", 1.0), ("cycle_time_ratio", "x baseline", 1.0),
                 ("sway_rms_m", "sway RMS [mm]", 1e3), ("sway_rms_ratio", "x baseline", 1.0),
                 ("sway_peak_m", "sway peak [mm]", 1e3), ("residual_sway_pp_m", "residual sway p-p [mm]", 1e3),
                 ("peak_chamber_pressure_pa", "peak chamber p [MPa]", 1e-6),
                 ("min_chamber_pressure_pa", "min chamber p [MPa]", 1e-6),
                 ("hydraulic_energy_j", "hydraulic energy [kJ]", 1e-3))


def _cycle_lines(doc: dict) -> list[str]:
    c = doc["cycle"]
    f1 = ", ".join(f"{r['waypoint']} {r['f1_hz']:.3g} Hz" for r in c["f1_along_cycle"])
    best = c.get("fastest_without_more_sway")
    verdict = ("no controller finished the cycle with no more sway than the baseline" if best is None else
               f"fastest with no more sway than {c['baseline']}: **{best['controller']}**, {best['cycle_time_s']:.2f} s "
               f"({best['cycle_time_ratio']:.2f} x), sway RMS {best['sway_rms_ratio']:.2f} x")
    lines = ["", "## Loading cycle", "", f"Waypoints: {' -> '.join(w['name'] for w in c['waypoints'])}; end: "
             f"{c['end_criterion']}. f1 along the cycle (model): {f1}. Sway: the tip high-passed at 0.5 x the lowest "
             "f1 (freqmap.simulate.cycle).", "", verdict + ".", ""]
    head = ["controller"] + [h for _k, h, _s in CYCLE_COLUMNS]
    return lines + _table(head, [[r["controller"]] + [_cell(r.get(k), sc) for k, _h, sc in CYCLE_COLUMNS]
                                 for r in doc["controllers"]])


def render_markdown(doc: dict) -> str:
    """summary.md of a summary.json document."""
    s, m = doc["scenario"], doc["map"]
    lines = [f"# freqmap simulate: {s['name']} on {s['crane']}", "",
             f"Scenario `{s['path']}`; pose lift {s['pose']['lift_stroke_m']:g} m, jib {s['pose']['jib_stroke_m']:g} m, "
             f"extension {s['pose']['extension_m']:g} m, tip mass {s['pose']['tip_mass_kg']:g} kg; command: "
             f"{s['command']}; {s['duration_s']:g} s at a controller sample time of {s['sample_time_s'] * 1e3:g} ms, "
             f"integration step {s['integration_step_s'] * 1e3:g} ms.",
             f"Map: {m.get('kind')} ({Path(m['path']).name if m.get('path') else 'none'}, crane {m.get('crane')}). "
             f"f1 of the model at the start pose {doc['f1_model_start_hz']:.4g} Hz.", "",
             f"Metrics after the stop (window from the joystick release to the end: {doc['window_after_stop_s']:g} s, "
             f"{doc['window_after_stop_s'] * doc['f1_model_start_hz']:.3g} periods of f1); percentages of "
             f"{doc['baseline']} = 100. Definitions: freqmap.simulate.metrics.", ""]
    head = ["controller"] + [h for _k, h, _s in METRIC_COLUMNS]
    lines += _table(head, [[r["controller"]] + [_cell(r.get(k), sc) for k, _h, sc in METRIC_COLUMNS]
                           for r in doc["controllers"]])
    if doc.get("cycle"):
        lines += _cycle_lines(doc)
    th = doc["thesis"]
    lines += ["", "## Against the thesis (Tables 4.1 and 4.2)", "", th["cranes"] + ".", "",
              "Table 4.1, tip acceleration RMS (ramp 0.4 s = 100):", ""]
    lines += _table(["controller", "thesis simulation", "thesis %", "thesis test drive", "this run [m/s^2]", "this run %"],
                    [[r["controller"], _cell(r["thesis_simulation_rms"], 1), _cell(r["thesis_simulation_pct"], 1),
                      _cell(r["thesis_test_drive_rms"], 1), _cell(r["simulated_tip_acceleration_rms_m_s2"], 1),
                      _cell(r["simulated_pct"], 1)] for r in th["table_4_1"]])
    lines += ["", "Table 4.2, RMS with the ramp = 100 (thesis: field, manual drives):", ""]
    lines += _table(["controller", "thesis pressure", "thesis stress", "p_A vibration", "p_A unfiltered", "tip acc."],
                    [[r["controller"], _cell(r["thesis_pressure_pct"], 1), _cell(r["thesis_stress_pct"], 1),
                      _cell(r["simulated_pressure_vibration_pct"], 1), _cell(r["simulated_pressure_unfiltered_pct"], 1),
                      _cell(r["simulated_tip_acceleration_pct"], 1)] for r in th["table_4_2"]])
    lines += ["", "Directions:", ""]
    lines += _table(["claim", "thesis", "this run", "match"],
                    [[c["claim"], "yes" if c["thesis"] else "no",
                      "-" if c["simulation"] is None else ("yes" if c["simulation"] else "no"),
                      "-" if c["match"] is None else ("yes" if c["match"] else "**no**")] for c in th["directions"]])
    return "\n".join(lines) + "\n"

"""The virtual test drive (thesis chapter 4): the crane in time with the runtime controllers in the loop.

``scenario`` (TOML scenario files, validated), ``controllers`` (names and per-sample steppers over the
runtime objects), ``loop`` (one controller with :class:`freqmap.model.DynamicCrane`; the coefficient file),
``metrics`` (after the stop, Table 4.2), ``summary`` (summary.json/md and the thesis comparison), ``plots``
(Figures 4.4-4.6) and ``run`` (`freqmap simulate`: the controllers in parallel, outputs).
"""

from freqmap.simulate.controllers import ControllerSpec, Stepper, make_stepper, parse_controller
from freqmap.simulate.loop import RECORD_FIELDS, f1_at_stop_hz, resolve_map, simulate_controller
from freqmap.simulate.metrics import (
    command_stop_s,
    highpass,
    peak_to_peak,
    ringing_amplitude,
    rms,
    run_metrics,
    settled_value,
    settling_time_s,
    time_to_fraction_s,
)
from freqmap.simulate.plots import PLOTS, write_plots
from freqmap.simulate.run import default_out_dir, run_key, run_scenario, simulate_all
from freqmap.simulate.scenario import (
    DEFAULT_CONTROLLERS,
    DEFAULT_SAMPLE_TIME_S,
    CommandProfile,
    ControllerSettings,
    MapSource,
    Scenario,
    load_scenario,
    parse_scenario,
)
from freqmap.simulate.summary import controller_rows, render_markdown, thesis_comparison

__all__ = [
    "DEFAULT_CONTROLLERS",
    "DEFAULT_SAMPLE_TIME_S",
    "PLOTS",
    "RECORD_FIELDS",
    "CommandProfile",
    "ControllerSettings",
    "ControllerSpec",
    "MapSource",
    "Scenario",
    "Stepper",
    "command_stop_s",
    "controller_rows",
    "default_out_dir",
    "f1_at_stop_hz",
    "highpass",
    "load_scenario",
    "make_stepper",
    "parse_controller",
    "parse_scenario",
    "peak_to_peak",
    "render_markdown",
    "ringing_amplitude",
    "resolve_map",
    "rms",
    "run_key",
    "run_metrics",
    "run_scenario",
    "settled_value",
    "settling_time_s",
    "simulate_all",
    "simulate_controller",
    "thesis_comparison",
    "time_to_fraction_s",
    "write_plots",
]

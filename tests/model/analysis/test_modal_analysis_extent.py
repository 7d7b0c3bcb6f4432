"""How many modes the modal analysis solves (freqmap.model.analysis.modes.modal_analysis, issue 15).

It solves the returned modes only, and more where they are needed: where f1 lies behind rigid/spurious modes
(EXTRA_MODES more at a time), where the damping's Ritz basis needs modes above the returned ones, and for the
projected damping fallback. Each test compares with a solve of the previous fixed 6 + EXTRA_MODES modes made
here directly (lowest_eigenpairs + damped_modes), not with stored numbers.
"""

from __future__ import annotations

import numpy as np
import pytest

import freqmap.model.analysis.modes as modes
from freqmap.model import CraneModel, modal_analysis, single_thread_blas, solve_static
from freqmap.model.analysis.damping import damped_modes
from freqmap.model.analysis.linear_system import linear_system, project
from freqmap.model.analysis.modes import EXTRA_MODES, lowest_eigenpairs
from freqmap.variants import available_cranes, load_crane


def _reference(model, n_modes):
    """Frequencies [Hz] and damping ratios of the first ``n_modes`` from a fixed max(n, 6) + EXTRA_MODES solve."""
    M, K, D, N = linear_system(model, damped=True)
    Mr, Kr, Dr = (project(model, N, A) for A in (M, K, D))
    Mr, Kr, Dr = (0.5 * (A + A.T) for A in (Mr, Kr, Dr))
    lam, V = lowest_eigenpairs(Kr, Mr, max(n_modes, 6) + EXTRA_MODES)
    om = np.sqrt(np.maximum(lam, 0.0))
    return om[:n_modes] / (2 * np.pi), damped_modes(Mr, Kr, Dr, V, om).zeta[:n_modes]


@pytest.mark.parametrize("name", available_cranes())
@pytest.mark.parametrize("n_modes", [6, 10])
def test_solving_only_the_returned_modes_changes_nothing(name, n_modes, workspace_points):
    # frequencies to 1e-8 relative (the subset solve's tolerance), damping ratios to 1e-8 absolute (the
    # iteration's: cubic convergence below RQI_TOL); the Ritz basis and the fallback get their extra modes
    crane = load_crane(name)
    model = CraneModel(crane)
    with single_thread_blas():
        for p in workspace_points(crane, 6, seed=41):
            model.set_point(p)
            solve_static(model)
            r = modal_analysis(model, n_modes=n_modes, damped=True)
            f_ref, z_ref = _reference(model, n_modes)
            np.testing.assert_allclose(r["frequencies_hz"], f_ref, rtol=1e-8, err_msg=f"{name} {p}")
            np.testing.assert_allclose(r["damping_ratios"], z_ref, rtol=0, atol=1e-8, err_msg=f"{name} {p}")


def test_n_damped_computes_the_first_structural_modes_only(workspace_points):
    crane = load_crane("patu655")
    model = CraneModel(crane)
    with single_thread_blas():
        for p in workspace_points(crane, 4, seed=42):
            model.set_point(p)
            solve_static(model)
            full = modal_analysis(model, n_modes=10, damped=True)
            part = modal_analysis(model, n_modes=10, damped=True, n_damped=4)
            structural = [i for i, k in enumerate(part["kinds"]) if k == "structural"]
            last = structural[3] if len(structural) >= 4 else 9
            # fewer light modes make a smaller Ritz basis: the same roots within the method's accuracy (the
            # issue's 1e-4; measured <= 2.5e-6 here)
            np.testing.assert_allclose(part["damping_ratios"][:last + 1], full["damping_ratios"][:last + 1],
                                       rtol=0, atol=1e-4)
            assert np.isnan(part["damping_ratios"][last + 1:]).all(), part["damping_ratios"]
            # a different number of modes solved (4 + 3 against 10 + 3): the subset solve's tolerance
            np.testing.assert_allclose(part["frequencies_hz"], full["frequencies_hz"], rtol=1e-8)


def test_f1_behind_the_returned_modes_is_found_by_solving_more(monkeypatch, workspace_points):
    # the six lowest modes made "rigid" by a frequency floor just above the sixth: f1 is then the seventh mode,
    # which a fixed solve of the returned six would never see
    crane = load_crane("tj71f72")
    model = CraneModel(crane)
    p = workspace_points(crane, 1, seed=43)[0]
    model.set_point(p)
    with single_thread_blas():
        solve_static(model)
        f_ref, _ = _reference(model, 12)
        monkeypatch.setattr(modes, "F_MIN_HZ", 0.5 * (f_ref[5] + f_ref[6]))
        r = modal_analysis(model, n_modes=6, damped=False)
    assert r["f1_index"] == 6
    assert r["f1_hz"] == pytest.approx(f_ref[6], rel=1e-8)
    assert r["kinds"] == ["rigid"] * 6


def test_no_structural_mode_among_all_of_them_is_a_solver_error(monkeypatch, workspace_points):
    # every mode "rigid": the analysis solves more until none is left, then refuses (never a frequency)
    from freqmap.errors import SolverError

    crane = load_crane("tj71f100")
    model = CraneModel(crane)
    model.set_point(workspace_points(crane, 1, seed=44)[0])
    with single_thread_blas():
        solve_static(model)
        monkeypatch.setattr(modes, "F_MIN_HZ", 1e12)
        with pytest.raises(SolverError, match="no structural mode"):
            modal_analysis(model, n_modes=6, damped=False)

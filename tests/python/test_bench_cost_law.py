"""make bench-default's extrapolation to the dish (tests/bench/bench.py): the cost law read
from a raftbox log's progress lines, checked on a synthetic log written from a known law, and
the dish's Box2D time against the same law summed step by step."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests" / "bench"))

from bench import PROGRESS_INTERVAL, box2d_cost_law, dish_box2d_hours  # noqa: E402

T_END, FRONT_END, DT = 780.0, 240.0, 0.1  # tau, d, tau
C_END, EXPONENT = 0.2, 2.0  # Box2D's seconds per step at FRONT_END, the law's exponent


def front(t: np.ndarray) -> np.ndarray:
    """R_s(t) in d: the spreading law's t^(3/4) through (T_END, FRONT_END)."""
    return FRONT_END * (t / T_END) ** 0.75


def step_cost(t: np.ndarray) -> np.ndarray:
    """Wall seconds per step of the synthetic run, all of it Box2D's."""
    return C_END * (front(t) / FRONT_END) ** EXPONENT


def synthetic_log() -> str:
    """raftbox's progress lines for a run whose steps cost step_cost: one line at the first
    step after each PROGRESS_INTERVAL seconds, as csrc/run.c writes them to a log."""
    times = np.arange(1, int(T_END / DT) + 1) * DT
    clock = np.cumsum(step_cost(times))
    lines, reported = [], 0.0
    for step, (t, now) in enumerate(zip(times, clock), start=1):
        if now - reported >= PROGRESS_INTERVAL:
            reported = now
            lines.append(f"raftbox: t = {t:.4g} tau  R_s = {front(t):.4g} d  step {step}/{len(times)}  "
                         f"frame 1/200  {1 / step_cost(t):.0f} steps/s  ETA 1m0s")
    return "\n".join(lines) + "\n"


def test_the_cost_law_is_read_from_the_progress_lines():
    c_last, p, front_last, t_last = box2d_cost_law(synthetic_log(), solver_share=0.5)
    assert p == pytest.approx(EXPONENT, abs=0.1)
    assert front_last == pytest.approx(front(np.array(t_last)), rel=1e-3)
    assert T_END - t_last < 2 * PROGRESS_INTERVAL / (C_END / DT)  # the last line, within two intervals of the end
    assert c_last == pytest.approx(0.5 * step_cost(np.array(t_last)), rel=0.05)


def test_the_dish_is_the_measured_run_plus_the_law_summed_step_by_step():
    measured = float(np.sum(step_cost(np.arange(1, int(T_END / DT) + 1) * DT)))
    dish_front = 840.0
    t_dish = T_END * (dish_front / FRONT_END) ** (4.0 / 3.0)
    later_steps = np.arange(int(T_END / DT) + 1, int(t_dish / DT) + 1) * DT
    expected = (measured + float(np.sum(step_cost(later_steps)))) / 3600.0
    run = {"solver_s": measured, "step_s": measured, "frames_s": 0.0, "dt": DT, "t_end": T_END}
    hours, p = dish_box2d_hours(run, synthetic_log(), dish_front)
    assert hours == pytest.approx(expected, rel=0.1)
    assert p == pytest.approx(EXPONENT, abs=0.1)


def test_a_log_without_progress_lines_is_refused():
    with pytest.raises(ValueError, match="too few for a cost law"):
        box2d_cost_law("raftbox: wrote default.h5\n", solver_share=1.0)

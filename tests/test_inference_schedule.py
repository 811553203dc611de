"""Inference schedules (`wrench_act.rollout.schedule`): which predicted action each 50 Hz control step executes.

The policies here are stand-ins for a network (a chunk whose action k encodes the step it was predicted for, and a
configurable inference time); the schedules under test are the real ones.
"""

import math
import resource
import time

import numpy as np
import pytest

from wrench_act.rollout.schedule import (
    PAPER_INFERENCE_HZ,
    AsyncSchedule,
    EnsembleSchedule,
    InferenceSchedule,
    SyncSchedule,
    is_inference_step,
)

PERIOD_S = 0.02
CHUNK = 50


def involuntary_switches() -> int:
    """How often the OS has preempted the calling thread so far (Linux `ru_nivcsw` of RUSAGE_THREAD)."""
    return resource.getrusage(resource.RUSAGE_THREAD).ru_nivcsw


def step_coded_policy(inference_s: float, stall_after: int | None = None, stall_s: float = 0.0):
    """A policy whose action k, predicted from the observation of step n, is [n + k]: the step it is meant for.
    It takes `inference_s` per call, and `stall_s` once on call number `stall_after`."""
    calls = {"n": 0}

    def predict(observed_step: float) -> np.ndarray:
        calls["n"] += 1
        time.sleep(inference_s + (stall_s if calls["n"] == stall_after else 0.0))
        return (observed_step + np.arange(CHUNK, dtype=float))[:, None]

    predict.calls = calls
    return predict


def run_wall_clock(schedule, steps: int) -> dict:
    """A 50 Hz wall-clock control loop. A step misses its deadline when its action is ready after the end of its
    20 ms period. Misses where the loop slept on time and the OS woke it late, or the OS preempted it during the
    step (this VM stalls processes by 50-150 ms about once a second; nothing else runs in this test), and the late
    steps right after them, are the machine's, not the schedule's: a schedule that blocks waits voluntarily."""
    start = time.monotonic()
    executed, ages, now_steps, schedule_misses, machine_stalls, last_was_machine = [], [], [], 0, 0, False
    for step in range(steps):
        deadline_start = start + step * PERIOD_S
        remaining = deadline_start - time.monotonic()
        time.sleep(max(0.0, remaining))
        woke, switches = time.monotonic(), involuntary_switches()
        machine = woke > deadline_start + PERIOD_S / 2 if remaining > 0.0 else last_was_machine
        now_steps.append((woke - start) / PERIOD_S)
        result = schedule.step(step, woke, now_steps[-1])  # the observation: its own time, in steps
        done = time.monotonic()
        missed = done > deadline_start + PERIOD_S
        machine = machine or involuntary_switches() > switches  # preempted by the OS during the step
        if missed:
            machine_stalls += int(machine)
            schedule_misses += int(not machine)
        last_was_machine = missed and machine
        executed.append(None if result.action is None else float(result.action[0]))
        ages.append(result.age_s)
    return {
        "executed": executed,
        "ages": ages,
        "now_steps": now_steps,
        "schedule_misses": schedule_misses,
        "machine_stalls": machine_stalls,
    }


def test_async_schedule_with_a_60_ms_policy_misses_no_deadline_and_executes_the_action_for_now() -> None:
    schedule = AsyncSchedule(step_coded_policy(0.06), InferenceSchedule(mode="async"), time.monotonic)
    try:
        run = run_wall_clock(schedule, steps=100)
    finally:
        schedule.close()

    assert run["schedule_misses"] == 0, run
    done = [(now, action) for now, action in zip(run["now_steps"], run["executed"], strict=True) if action is not None]
    assert len(done) >= 90, f"only {len(done)} of 100 steps had an action"
    # Time-aligned: the action executed at time t is the one predicted for t (rounding to whole steps: +-1 step),
    # also in the catch-up steps after a machine stall.
    assert all(abs(action - now) <= 1.0 for now, action in done), done
    ages = np.array([age for age in run["ages"] if math.isfinite(age)])
    assert 0.06 <= np.median(ages) <= 0.06 + 2 * PERIOD_S + 0.03, f"median age {np.median(ages):.3f} s"


def test_sync_schedule_with_the_same_policy_misses_every_deadline() -> None:
    """The contrast that makes the async test meaningful: waiting 60 ms for each inference breaks 20 ms steps."""
    schedule = SyncSchedule(step_coded_policy(0.06), InferenceSchedule(mode="sync"), time.monotonic)
    run = run_wall_clock(schedule, steps=10)

    assert run["schedule_misses"] + run["machine_stalls"] == 10
    assert run["executed"] == pytest.approx(run["now_steps"])  # one fresh action per step: the one for its observation


def test_stalled_policy_leaves_steps_without_an_action_once_the_age_limit_passes() -> None:
    """The worker stalls 0.5 s on its 5th inference; with a 0.2 s age limit the steps in the stall get no action
    (the caller holds zero wrench), and actions resume once inference does."""
    schedule = AsyncSchedule(
        step_coded_policy(0.03, stall_after=5, stall_s=0.5),
        InferenceSchedule(mode="async", max_action_age_s=0.2),
        time.monotonic,
    )
    try:
        run = run_wall_clock(schedule, steps=60)
    finally:
        schedule.close()

    stale = [step for step, action in enumerate(run["executed"]) if action is None and math.isfinite(run["ages"][step])]
    assert len(stale) >= 10, f"stale steps {stale}"
    assert all(run["ages"][step] > 0.2 for step in stale)
    assert run["executed"][-1] is not None, "actions resume after the stall"


@pytest.mark.parametrize("inference_hz", PAPER_INFERENCE_HZ)
def test_inference_hz_queries_the_policy_that_often_and_runs_the_chunk_open_loop_between(inference_hz) -> None:
    clock = {"t": 0.0}
    predict = step_coded_policy(0.0)
    schedule = SyncSchedule(predict, InferenceSchedule(mode="sync", inference_hz=inference_hz), lambda: clock["t"])
    executed, queried = [], []
    for step in range(100):  # 2 s at 50 Hz
        clock["t"] = step * PERIOD_S
        result = schedule.step(step, clock["t"], step)
        executed.append(float(result.action[0]))
        queried.append(result.inferred)

    assert predict.calls["n"] == round(2 * inference_hz), "queries per 2 s"
    assert executed == [float(step) for step in range(100)], "open-loop steps execute the chunk's action for them"
    gaps = np.diff(np.flatnonzero(queried))
    assert set(gaps) <= {math.floor(50 / inference_hz), math.ceil(50 / inference_hz)}, gaps


def test_inference_steps_of_30_hz_alternate_two_two_one() -> None:
    steps = [step for step in range(10) if is_inference_step(step, 30.0, 50.0)]
    assert steps == [0, 2, 4, 5, 7, 9]


def test_ensemble_executes_act_s_weighted_mean_of_every_chunk_s_prediction_for_the_step() -> None:
    """Chunk n predicts 10 * n + k for step n + k. At step 2 ACT's ensembling weighs chunk 0 (oldest) by
    exp(0), chunk 1 by exp(-0.01), chunk 2 by exp(-0.02)."""
    clock = {"t": 0.0}

    def predict(observed_step: int) -> np.ndarray:
        return (10.0 * observed_step + np.arange(CHUNK, dtype=float))[:, None]

    schedule = EnsembleSchedule(predict, InferenceSchedule(mode="ensemble"), lambda: clock["t"], chunk_size=CHUNK)
    actions = [float(schedule.step(step, 0.0, step).action[0]) for step in range(3)]

    w = np.exp(-0.01 * np.arange(3))
    expected = (w[0] * 2.0 + w[1] * 11.0 + w[2] * 20.0) / w.sum()  # chunk n's value for step 2: 10 n + (2 - n)
    assert actions[:2] == [0.0, pytest.approx((1.0 + np.exp(-0.01) * 10.0) / (1.0 + np.exp(-0.01)))]
    assert actions[2] == pytest.approx(expected, rel=1e-6)


def test_schedule_config_rejects_an_age_limit_shorter_than_its_open_loop_horizon() -> None:
    with pytest.raises(ValueError, match="shorter than one inference period"):
        InferenceSchedule(mode="sync", inference_hz=1.0, max_action_age_s=0.5)

"""A trained LeRobot policy as the inference schedules see it: an observation frame in, a chunk of actions out.

`PolicyProcess` runs it in a process of its own, so that inference holds neither the GIL nor the core the 50 Hz
loop needs (on this 2-core VM, a policy thread beside the loop left it 40-80 % of its deadlines).

Loading is LeRobot's (`get_policy_class(...).from_pretrained`, `make_pre_post_processors` with the checkpoint's
saved normalization), and so is the observation preparation (`prepare_observation_for_inference`); the chunk
comes from the policy's own `predict_action_chunk` (or the same forward run by another engine,
`wrench_act.policies.wrench_act.inference_engine`), unnormalized by its postprocessor.
"""

import logging
import multiprocessing
import os
import signal
import threading
from typing import Any

import numpy as np
import torch

from wrench_act.policies.wrench_act.inference_engine import InferenceEngine, make_chunk_function

logger = logging.getLogger(__name__)

# The policy process's niceness (Linux CFS weight ~10x below the loop's at 0); raising it needs no privileges.
POLICY_NICENESS = 10


class PolicyChunks:
    """`__call__(observation_frame) -> (chunk_size, action_dim)` numpy array of unnormalized actions."""

    def __init__(
        self,
        policy_config,
        device: str,
        task: str,
        robot_type: str,
        torch_threads: int | None,
        engine: InferenceEngine | None = None,
    ) -> None:
        from lerobot.policies.factory import get_policy_class, make_pre_post_processors

        if torch_threads is not None:
            # The 50 Hz loop needs a core of its own while the policy infers (async schedule on few cores).
            torch.set_num_threads(torch_threads)
        self.device = torch.device(device)
        policy_class = get_policy_class(policy_config.type)
        self.policy = policy_class.from_pretrained(policy_config.pretrained_path, config=policy_config)
        self.policy.to(self.device).eval()
        self.preprocessor, self.postprocessor = make_pre_post_processors(
            policy_cfg=policy_config,
            pretrained_path=policy_config.pretrained_path,
            preprocessor_overrides={"device_processor": {"device": device}},
        )
        self.task, self.robot_type = task, robot_type
        self.chunk_size = int(getattr(policy_config, "chunk_size", 1))
        engine = engine or InferenceEngine()
        if engine.backend != "eager" and self.device.type != "cpu":
            raise ValueError(f"engine {engine.name} is a CPU engine; on {device} use the eager engine")
        self.predict_chunk = make_chunk_function(self.policy, engine, torch_threads)

    def reset(self) -> None:
        self.policy.reset()
        self.preprocessor.reset()
        self.postprocessor.reset()

    def __call__(self, observation: dict[str, Any]) -> np.ndarray:
        from lerobot.policies.utils import prepare_observation_for_inference

        with torch.inference_mode():
            batch = prepare_observation_for_inference(dict(observation), self.device, self.task, self.robot_type)
            batch = self.preprocessor(batch)
            chunk = self.predict_chunk(batch)
            chunk = self.postprocessor(chunk)
        return chunk.squeeze(0).to("cpu").numpy()


class PolicyProcess:
    """`PolicyChunks` in a spawned process; the same calls. A crash there raises `RuntimeError` here.

    Calls may come from several threads (the inference worker predicts while the loop resets between episodes):
    each request and its reply are one exchange on the pipe, so no caller ever reads another call's reply.
    """

    def __init__(
        self,
        policy_config,
        device: str,
        task: str,
        robot_type: str,
        torch_threads: int | None,
        engine: InferenceEngine | None = None,
        start_timeout_s: float = 300.0,
    ) -> None:
        context = multiprocessing.get_context("spawn")  # fork would copy this process's threads' locks
        self._conn, child = context.Pipe()
        self._proc = context.Process(
            target=_serve,
            args=(child, policy_config, device, task, robot_type, torch_threads, engine),
            name="wrench_act policy",
            daemon=True,
        )
        self._proc.start()
        child.close()
        self._exchange = threading.Lock()
        if not self._conn.poll(start_timeout_s):
            self.close()
            raise RuntimeError(f"the policy process did not load the policy within {start_timeout_s:.0f} s")
        self.chunk_size = self._reply()

    def _reply(self) -> Any:
        try:
            ok, value = self._conn.recv()
        except (EOFError, OSError):
            self._proc.join(timeout=1.0)
            raise RuntimeError(f"the policy process died (exit code {self._proc.exitcode})") from None
        if not ok:
            raise value
        return value

    def __call__(self, observation: dict[str, Any]) -> np.ndarray:
        with self._exchange:
            self._conn.send(("predict", observation))
            return self._reply()

    def reset(self) -> None:
        with self._exchange:
            self._conn.send(("reset", None))
            self._reply()

    def close(self) -> None:
        try:
            self._conn.send(None)
        except OSError:
            pass
        self._proc.join(timeout=5.0)
        if self._proc.is_alive():
            self._proc.kill()
            self._proc.join()
        self._conn.close()


def _serve(
    conn,
    policy_config,
    device: str,
    task: str,
    robot_type: str,
    torch_threads: int | None,
    engine: InferenceEngine | None,
) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the rollout's to handle; it then closes this process
    # Below the control loop's priority: when both want the same core, the 50 Hz step goes first.
    os.nice(POLICY_NICENESS)
    try:
        chunks = PolicyChunks(policy_config, device, task, robot_type, torch_threads, engine)
    except Exception as exc:  # noqa: BLE001 - sent to the rollout, which raises it
        conn.send((False, exc))
        return
    conn.send((True, chunks.chunk_size))
    while True:
        try:
            message = conn.recv()
        except (EOFError, OSError):
            return
        if message is None:
            return
        command, observation = message
        try:
            if command == "predict":
                conn.send((True, chunks(observation)))
            else:
                chunks.reset()
                conn.send((True, None))
        except Exception as exc:  # noqa: BLE001 - sent to the rollout, which raises it
            conn.send((False, exc))

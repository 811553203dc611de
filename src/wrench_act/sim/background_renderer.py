"""The twin's cameras rendered off the control loop, in a thread of their own, like a real camera's frames.

A real camera streams on its own; the robot's observation takes its newest frame, a little older than the arm
state beside it. Rendering the twin's three cameras inside the observation instead puts 8 ms (96 x 128) to 25 ms
(240 x 320) on every 50 Hz step's critical path. Here an observation at state k gets the frames rendered from state
k - 1 (one control period, 20 ms, earlier: a camera latency, not a guess of one), and the render of state k runs
in the background while the caller computes and sends its action and the physics steps.

It is deterministic: the frames of observation k are always those of state k - 1, however the threads are
scheduled, because the observation waits for that render to finish. The first observation of an episode (and the
first after a reset) has no earlier state and is rendered from its own state.

MuJoCo releases the GIL while it renders, so the render uses the other core. The thread owns its renderer and GL
context from creation to `close()`; the renderer reads a private copy of the state (`mj_copyData`), never the
live `MjData` the physics steps.
"""

import atexit
import logging
import threading
import weakref

import mujoco
import numpy as np

logger = logging.getLogger(__name__)

# How long an observation waits for the camera thread's render, and start-up for its renderer (s).
RENDER_TIMEOUT_S = 10.0
START_TIMEOUT_S = 60.0

Stamp = tuple[int, float]  # (episode index, simulated time s) of the state an observation reads


class BackgroundRenderer:
    """`frames(data, stamp)`: the cameras' images for the observation at `stamp`; see the module docstring."""

    def __init__(self, model: mujoco.MjModel, height: int, width: int, cameras: tuple[str, ...]) -> None:
        self._model, self._height, self._width, self._cameras = model, height, width, cameras
        self._snapshot = mujoco.MjData(model)
        self._cv = threading.Condition()
        self._pending: Stamp | None = None  # the snapshot's stamp, rendering or queued
        self._rendered: tuple[Stamp, dict[str, np.ndarray]] | None = None
        self._delivered: tuple[Stamp, dict[str, np.ndarray]] | None = None
        self._error: BaseException | None = None
        self._running = True
        self._ready = threading.Event()
        self._thread = threading.Thread(target=self._work, name="twin cameras", daemon=True)
        self._thread.start()
        self._ready.wait(timeout=START_TIMEOUT_S)
        if self._error is not None or not self._ready.is_set():
            self.close()
            raise RuntimeError("the twin's camera thread could not create its renderer") from self._error
        # Registered once the renderer exists, so after MuJoCo's own EGL exit hook, and run before it (atexit runs
        # the last registered first): the thread frees its GL context while EGL is still up.
        ref = weakref.ref(self)
        atexit.register(lambda: ref() is not None and ref().close())

    def frames(self, data: mujoco.MjData, stamp: Stamp) -> dict[str, np.ndarray]:
        """Images (H, W, 3) uint8 per camera for the observation of `data` at `stamp`: those of the previous
        observation's state, or of this one at an episode's first observation. Then starts rendering `data`."""
        if self._delivered is not None and self._delivered[0] == stamp:
            return self._delivered[1]
        with self._cv:
            previous = self._wait_rendered()
            if previous is None or previous[0][0] != stamp[0] or previous[0][1] > stamp[1]:
                # A new episode, nothing earlier to show: render this state now; it also serves the next one.
                self._submit(data, stamp)
                previous = self._wait_rendered()
            else:
                self._submit(data, stamp)
        self._delivered = (stamp, previous[1])
        return previous[1]

    def _submit(self, data: mujoco.MjData, stamp: Stamp) -> None:
        mujoco.mj_copyData(self._snapshot, self._model, data)  # the worker is idle: _wait_rendered returned
        self._pending, self._rendered = stamp, None
        self._cv.notify_all()

    def _wait_rendered(self) -> tuple[Stamp, dict[str, np.ndarray]] | None:
        while self._pending is not None and self._rendered is None and self._error is None:
            if not self._cv.wait(timeout=RENDER_TIMEOUT_S):
                raise RuntimeError(f"the twin's camera thread rendered nothing for {RENDER_TIMEOUT_S:.0f} s")
        if self._error is not None:
            raise RuntimeError("the twin's camera thread failed") from self._error
        return self._rendered

    def _work(self) -> None:
        renderer = None
        try:
            renderer = mujoco.Renderer(self._model, self._height, self._width)
            self._ready.set()
            while True:
                with self._cv:
                    while self._running and (self._pending is None or self._rendered is not None):
                        self._cv.wait()
                    if not self._running:
                        return
                    stamp = self._pending
                frames = {}
                for camera in self._cameras:
                    renderer.update_scene(self._snapshot, camera=camera)
                    frames[camera] = renderer.render().copy()
                with self._cv:
                    self._rendered = (stamp, frames)
                    self._cv.notify_all()
        except BaseException as exc:  # noqa: BLE001 - raised again from the observation that waits for it
            logger.exception("the twin's camera thread failed")
            with self._cv:
                self._error = exc
                self._cv.notify_all()
            self._ready.set()
        finally:
            if renderer is not None:
                renderer.close()  # in the thread whose GL context it is

    def close(self) -> None:
        """Stop the thread; it frees its renderer. Idempotent."""
        with self._cv:
            self._running = False
            self._cv.notify_all()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout=10.0)

"""One error hierarchy for wrench_act: every failure a user can act on has a named type."""


class WrenchActError(Exception):
    """Base class of every error raised by wrench_act."""


class InvalidWrenchError(WrenchActError, ValueError):
    """A commanded wrench is malformed: wrong shape, missing keys or non-finite values.

    Raised before anything reaches the arm; the arm is left commanding zero wrench.
    """


class SafetyFaultError(WrenchActError, RuntimeError):
    """The safety layer stopped the arm (speed or force far beyond limits, or a dead controller)."""


class PayloadMismatchError(SafetyFaultError):
    """The follower's payload check found the configured payload (mass or centre of gravity) wrong, or could not
    tell because the tool was touched; force mode was not started."""


class PayloadNotCheckedError(WrenchActError, RuntimeError):
    """`lerobot-record` was started on a real follower whose configured payload has no passed payload check saved;
    nothing was connected and no dataset was created."""


class ZeroingRefusedError(WrenchActError, RuntimeError):
    """An F/T sensor zeroing was refused because the tool moved or read a load; the old zero is kept and the
    arm runs on, holding zero wrench."""


class ArmNotConnectedError(WrenchActError, ConnectionError):
    """An arm backend was used before `connect()` or after `disconnect()`."""


class TwinNotFoundError(WrenchActError, LookupError):
    """A leader looked for a follower twin that no follower has started in this process."""


class ArmConnectionLostError(WrenchActError, ConnectionError):
    """The link to the arm dropped while in use; the arm's own watchdog stops force mode."""


class TeleopStreamLostError(WrenchActError, ConnectionError):
    """A teleoperation stream (the VR controller's) stopped for longer than its limit."""

"""Where a twin leader finds its follower in the same process (on hardware it reads the follower controller)."""

from typing import TYPE_CHECKING

from wrench_act.errors import TwinNotFoundError

if TYPE_CHECKING:
    from wrench_act.sim.follower_arm import TwinFollowerArm

_FOLLOWERS: dict[str, "TwinFollowerArm"] = {}
_OPERATORS: set[str] = set()


def register_follower(twin_id: str, follower: "TwinFollowerArm") -> None:
    _FOLLOWERS[twin_id] = follower


def unregister_follower(twin_id: str, follower: "TwinFollowerArm") -> None:
    if _FOLLOWERS.get(twin_id) is follower:
        del _FOLLOWERS[twin_id]


def find_follower(twin_id: str) -> "TwinFollowerArm":
    try:
        return _FOLLOWERS[twin_id]
    except KeyError:
        raise TwinNotFoundError(
            f"no connected ur5e_follower twin with twin_id={twin_id!r} in this process "
            f"(connected: {sorted(_FOLLOWERS)}); connect the follower before asking the leader for an action"
        ) from None


def register_operator(twin_id: str) -> None:
    """A scripted person now stands at the leader paired with `twin_id`; only a person resets the scene."""
    _OPERATORS.add(twin_id)


def unregister_operator(twin_id: str) -> None:
    _OPERATORS.discard(twin_id)


def has_operator(twin_id: str) -> bool:
    return twin_id in _OPERATORS

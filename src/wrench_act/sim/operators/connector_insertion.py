"""Scripted people plugging the connector: the peg strategies, pressing hard enough to snap the latch (20 N)."""

from wrench_act.sim.operators.peg_insertion import PegInsertionOperator, PegOperatorParams
from wrench_act.sim.operators.peg_insertion_vr import PegInsertionVROperator, PegVROperatorParams


class ConnectorInsertionOperator(PegInsertionOperator):
    """Bilateral: align, find the opening, then a deliberate 28 N push through the detent."""

    def __init__(self, seed: int = 0) -> None:
        super().__init__(seed, PegOperatorParams(insert_force_n=28.0, max_hand_force_n=30.0))


class ConnectorInsertionVROperator(PegInsertionVROperator):
    """VR: aim 4 cm past the bottom, so the impedance spring pushes ~28 N on the detent (Kp 500 N/m)."""

    def __init__(self, seed: int = 0) -> None:
        super().__init__(seed, PegVROperatorParams(press_depth_m=0.04))

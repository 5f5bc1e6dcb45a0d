"""The lower layer's vector layout (SPEC §1), stored in every weight file; read from the native
module, whose one source is fgil-core (`robot/crane_x7.rs`, `nn/weights.rs`)."""

from __future__ import annotations

from fgil import _fgil

#: Input blocks (7 DOF each): current state, then the upper layer's point 10 NN steps ahead.
INPUT_ORDER: tuple[str, ...] = tuple(_fgil.INPUT_ORDER)
#: Output blocks: predicted next state, then next action (command).
OUTPUT_ORDER: tuple[str, ...] = tuple(_fgil.OUTPUT_ORDER)
#: The 7 DOF the network sees: CRANE-X7 J1, J2, J4..J7 and the hand (J3, the twist, is locked).
CRANE_X7_DOF_NAMES: tuple[str, ...] = tuple(_fgil.CRANE_X7_AXES[i] for i in _fgil.CRANE_X7_LEARNED_AXES)

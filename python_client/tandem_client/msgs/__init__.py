"""tandem's LCM message types (lcmtypes/*.lcm) and a decoder that picks the type by fingerprint.

The modules in :mod:`tandem_client.msgs.tandem` are lcm-gen 1.3.1's Python output, committed
unchanged (``tools/regen-msgs.sh`` regenerates them; a test checks that they are identical to
a fresh lcm-gen run). They import only ``struct`` and ``io``.

Default channels (lcmtypes/README.md) are in :data:`CHANNELS`.
"""

import io
import struct

from ..errors import TandemClientError
from .tandem import (daemon_status_t, human_pose_t, joint_preview_t, joint_target_t, robot_joint_state_t,
                     task_belief_t)

TYPES = (human_pose_t, robot_joint_state_t, joint_target_t, task_belief_t, daemon_status_t, joint_preview_t)

CHANNELS = {
    "TANDEM_HUMAN_POSE": human_pose_t,
    "TANDEM_ROBOT_STATE": robot_joint_state_t,
    "TANDEM_JOINT_TARGET": joint_target_t,
    "TANDEM_TASK_BELIEF": task_belief_t,
    "TANDEM_STATUS": daemon_status_t,
    "TANDEM_JOINT_PREVIEW": joint_preview_t,    # only with tandemd --preview-points K
}


def fingerprint(msg_type):
    """The type's 64-bit fingerprint as an unsigned integer (what lcm-gen's getHash gives)."""
    return msg_type._get_hash_recursive([])


BY_FINGERPRINT = {msg_type._get_packed_fingerprint(): msg_type for msg_type in TYPES}


class DecodeError(TandemClientError, ValueError):
    """A payload that is not a complete, well-formed message of a known type.

    ``reason`` is ``"fingerprint"`` (unknown or unexpected type) or ``"undecodable"``
    (truncated, trailing bytes, bad lengths or text). A :class:`~tandem_client.TandemClientError`
    like every error the client raises (so ``except TandemClientError`` catches it), and still
    a :class:`ValueError`, as it was before, for callers that catch that."""

    def __init__(self, reason, message):
        super().__init__(message)
        self.reason = reason


def decode(data, msg_type=None):
    """Decode one LCM payload (fingerprint first) into a message object.

    With ``msg_type`` the payload must be of that type; without it the type is found among
    :data:`TYPES` by its fingerprint. The whole payload must be consumed. Raises
    :class:`DecodeError` with ``reason`` ``"fingerprint"`` or ``"undecodable"``; never another
    exception for any byte string."""
    data = bytes(data)
    head = data[:8]
    if msg_type is None:
        msg_type = BY_FINGERPRINT.get(head)
        if msg_type is None:
            raise DecodeError("fingerprint", "unknown fingerprint %s (%d bytes)" % (head.hex() or "-", len(data)))
    elif head != msg_type._get_packed_fingerprint():
        raise DecodeError("fingerprint", "fingerprint %s is not %s's %s"
                          % (head.hex() or "-", msg_type.__name__, msg_type._get_packed_fingerprint().hex()))
    buf = io.BytesIO(data)
    buf.seek(8)
    try:
        msg = msg_type._decode_one(buf)
    except (struct.error, ValueError, UnicodeDecodeError, OverflowError, MemoryError, IndexError) as e:
        raise DecodeError("undecodable", "%s: %s (%d bytes)" % (msg_type.__name__, e, len(data))) from None
    if buf.tell() != len(data):
        raise DecodeError("undecodable", "%s: %d trailing bytes" % (msg_type.__name__, len(data) - buf.tell()))
    return msg


def to_dict(msg):
    """A message as a plain dict (tuples become lists), for JSON and printing."""
    def plain(v):
        if isinstance(v, (list, tuple)):
            return [plain(x) for x in v]
        return v
    return {name: plain(getattr(msg, name)) for name in msg.__slots__}


__all__ = ["TYPES", "CHANNELS", "BY_FINGERPRINT", "DecodeError", "decode", "fingerprint", "to_dict",
           "human_pose_t", "robot_joint_state_t", "joint_target_t", "task_belief_t", "daemon_status_t",
           "joint_preview_t"]

"""Decode outcome codes of the MAVLink edge: every received datagram gets exactly one.

Plain ints (fast to compare and to use as an index into a preallocated counter array).
ACCEPTED and OTHER are authentic frames from the expected peer; every code >= FIRST_REJECT is a
rejection. A datagram gets the first failing check, in this order (each check assumes the
earlier ones passed):

  framing   NOT_MAVLINK, TRUNCATED, BAD_FLAGS, BAD_LENGTH, UNKNOWN_MSGID, BAD_CRC
  signing   UNSIGNED, BAD_SIGNATURE
  sender    WRONG_SYSTEM (signed correctly, but not by the expected system/component id)
  freshness REPLAY (signing timestamp not newer than the last one of its stream, or a new
            stream's first timestamp more than one minute behind the local timestamp)
  -> OTHER  (a valid frame of another message kind: HEARTBEAT, TIMESYNC, HSV_LINK_STATUS, ...)
  content   BAD_LENGTH (payload longer than the expected message), then the project's one input
            check (fcs.law.input_check): NON_FINITE, OUT_OF_RANGE (its reasons, numbered here)
  sequence  STALE_STEP (step older than the last accepted one), DUPLICATE (the same step again)
  -> ACCEPTED

DECODER_FAULT counts an unexpected internal exception inside the decoder (a bug, never bad
input); it is contained so the 1 kHz loop survives, and must stay 0 (the tests check it).
"""
from __future__ import annotations

from fcs.law import input_check

ACCEPTED = 0
OTHER = 1
NOT_MAVLINK = 2      # empty, or first byte is not the MAVLink 2 magic 0xFD (MAVLink 1 included)
TRUNCATED = 3        # shorter than its header says (or than a header)
BAD_FLAGS = 4        # an incompat_flags bit this link does not understand (spec: must drop)
BAD_LENGTH = 5       # longer than its header says, or payload longer than the expected message
UNKNOWN_MSGID = 6    # message id not in the dialect (its CRC cannot be checked)
BAD_CRC = 7
UNSIGNED = 8         # valid frame without a signature: this link never accepts unsigned frames
BAD_SIGNATURE = 9
WRONG_SYSTEM = 10
REPLAY = 11
CONTENT_BASE = 12    # + fcs.law.input_check reason
NON_FINITE = CONTENT_BASE + input_check.NON_FINITE      # a float field is NaN or infinite
OUT_OF_RANGE = CONTENT_BASE + input_check.OUT_OF_RANGE  # outside the physical bounds (or an unknown mode/valid bit)
STALE_STEP = 14
DUPLICATE = 15
DECODER_FAULT = 16

N_REASONS = 17
FIRST_REJECT = NOT_MAVLINK

REASON_NAMES = (
    "accepted", "other", "not_mavlink", "truncated", "bad_flags", "bad_length", "unknown_msgid",
    "bad_crc", "unsigned", "bad_signature", "wrong_system", "replay",
    *input_check.REASONS[:2],   # non_finite, out_of_range (a datagram is never missing a channel)
    "stale_step", "duplicate", "decoder_fault",
)
assert len(REASON_NAMES) == N_REASONS and REASON_NAMES[OUT_OF_RANGE] == "out_of_range"


def reason_name(code: int) -> str:
    """Name of a reason code ('accepted', 'bad_crc', ...); 'reason_<n>' for an unknown code."""
    if 0 <= code < N_REASONS:
        return REASON_NAMES[code]
    return f"reason_{code}"


def is_authentic(code: int) -> bool:
    """True for ACCEPTED and OTHER: a correctly signed, fresh frame from the expected peer."""
    return code == ACCEPTED or code == OTHER


def counts_by_name(counts) -> dict[str, int]:
    """{'accepted': n, ...} from a counter array indexed by reason code (off the hot path)."""
    return {REASON_NAMES[i]: int(counts[i]) for i in range(N_REASONS)}

"""Check every frame of a run's traffic.tlog against the run's signing key, with stock pymavlink.

    python docs/verify_tlog_signatures.py logs/<run>

Needs the dialect installed once (`hsv dialect install`). pymavlink refuses a frame whose signature
does not match the key (it reads back as BAD_DATA); initial_timestamp=0 because the log's signing
timestamps are older than pymavlink's one-minute window for a new stream.
"""
import sys

from pymavlink import mavutil

run = sys.argv[1]
with open(f"{run}/link.key", "rb") as fh:
    key = fh.read()
log = mavutil.mavlink_connection(f"{run}/traffic.tlog", dialect="hsv")
log.setup_signing(key, sign_outgoing=False, initial_timestamp=0)
good = bad = 0
while (m := log.recv_match()) is not None:
    if m.get_type() == "BAD_DATA":
        bad += 1
    else:
        good += 1
print(f"{good} frames with a valid signature, {bad} refused")
sys.exit(1 if bad else 0)

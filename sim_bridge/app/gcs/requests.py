"""What a ground station asks the ground-station port, and the (read-only) answers.

`handle()` is given each checked frame (frames.GcsFrameReader) and queues answers; the port sends
them within its per-step budget through `next_answer()`. The rules (also in port.py and the
README): parameters are read-only (PARAM_SET -> PARAM_ERROR READ_ONLY + the unchanged PARAM_VALUE),
every command that would act is DENIED, other read requests and unknown commands are UNSUPPORTED,
MAV_CMD_REQUEST_MESSAGE of HEARTBEAT / AUTOPILOT_VERSION and MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES
are ACCEPTED and answered; MISSION_REQUEST_LIST -> MISSION_COUNT 0; FTP -> NAK; TIMESYNC answered.
Requests for another system (or component) are counted in `not_for_us` and not answered.
"""
from __future__ import annotations

import time
from collections import deque

from sim_bridge.app.gcs.params import ParamTable
from sim_bridge.app.gcs.status import FCS_COMPONENT_ID, GCS_SYSTEM_ID, VEHICLE_COMPONENT_ID
from sim_bridge.app.gcs.vehicle_messages import VehicleMessages

MAX_ANSWERS_QUEUED = 64
FTP_NO_FILE_OPS = frozenset({3, 4, 6, 11, 14, 15})  # list, open RO, create, open WO, CRC32, create dir
FTP_ERR_UNKNOWN_COMMAND, FTP_ERR_FILE_NOT_FOUND = 7, 10


class GcsRequests:
    def __init__(self, dialect, params: ParamTable, msgs: VehicleMessages, mode) -> None:
        d = self.d = dialect
        self.params = params
        self.msgs = msgs
        self._mode = mode                 # callable: the vehicle's present custom mode
        self._jobs: deque = deque()
        self.list_cursor = -1             # next PARAM_VALUE of a PARAM_REQUEST_LIST (-1: none)
        self.list_dest = None
        self._r = None                    # the reader of the frame being handled, and its buffer
        self._b = None
        self._handlers = {d.MAVLINK_MSG_ID_PARAM_REQUEST_LIST: self._on_param_list,
                          d.MAVLINK_MSG_ID_PARAM_REQUEST_READ: self._on_param_read,
                          d.MAVLINK_MSG_ID_PARAM_SET: self._on_param_set,
                          d.MAVLINK_MSG_ID_COMMAND_LONG: self._on_command,
                          d.MAVLINK_MSG_ID_COMMAND_INT: self._on_command,
                          d.MAVLINK_MSG_ID_MISSION_REQUEST_LIST: self._on_mission_list,
                          d.MAVLINK_MSG_ID_FILE_TRANSFER_PROTOCOL: self._on_ftp,
                          d.MAVLINK_MSG_ID_TIMESYNC: self._on_timesync}
        self._cmd_names = {k: v.name for k, v in d.enums["MAV_CMD"].items()}
        self._result_names = {k: v.name[len("MAV_RESULT_"):] for k, v in d.enums["MAV_RESULT"].items()}
        self.not_for_us = 0
        self.answers_dropped = 0
        self.param_sets_refused = 0
        self.commands: dict[str, int] = {}

    def handle(self, reader, buf, src) -> None:
        """Queue the answers to the frame `reader` has just checked (in `buf`, from address `src`)."""
        handler = self._handlers.get(reader.msgid)
        if handler is not None:
            self._r, self._b = reader, buf
            handler(src)

    def next_answer(self, with_list: bool = True):
        """(message, destination) of the next queued answer, then of a parameter list; or None."""
        if self._jobs:
            return self._jobs.popleft()
        if with_list and self.list_cursor >= 0:
            t, i = self.params, self.list_cursor
            self.list_cursor = i + 1 if i + 1 < len(t) else -1
            return self.msgs.param_value(t.ids[i], t.values[i], len(t), i), self.list_dest
        return None

    def _for_us(self, f: dict) -> bool:
        ok = f.get("target_system", 0) in (0, GCS_SYSTEM_ID) and \
            f.get("target_component", 0) in (0, VEHICLE_COMPONENT_ID, FCS_COMPONENT_ID)
        if not ok:
            self.not_for_us += 1
        return ok

    def _queue(self, msg, dest) -> None:
        if len(self._jobs) < MAX_ANSWERS_QUEUED:
            self._jobs.append((msg, dest))
        else:
            self.answers_dropped += 1

    def _param_id(self, raw: bytes) -> str:
        return raw.split(b"\0", 1)[0].decode("ascii", "replace")

    def _on_param_list(self, src) -> None:
        if self._for_us(self._r.fields(self._b)):
            self.list_cursor, self.list_dest = 0, src

    def _on_param_read(self, src) -> None:
        f = self._r.fields(self._b)
        if not self._for_us(f):
            return
        t = self.params
        name = self._param_id(f["param_id"])
        i = f["param_index"] if 0 <= f["param_index"] < len(t) else t.index_of(name)
        if i < 0:
            self._queue(self.msgs.param_error(self._r.sysid, self._r.compid, f["param_id"],
                                              f["param_index"], self.d.MAV_PARAM_ERROR_DOES_NOT_EXIST), src)
        else:
            self._queue(self.msgs.param_value(t.ids[i], t.values[i], len(t), i), src)

    def _on_param_set(self, src) -> None:
        f = self._r.fields(self._b)
        if not self._for_us(f):
            return
        self.param_sets_refused += 1
        t = self.params
        i = t.index_of(self._param_id(f["param_id"]))
        err = self.d.MAV_PARAM_ERROR_READ_ONLY if i >= 0 else self.d.MAV_PARAM_ERROR_DOES_NOT_EXIST
        self._queue(self.msgs.param_error(self._r.sysid, self._r.compid, f["param_id"], i, err), src)
        if i >= 0:  # the parameter protocol's answer to a set: the value in force, unchanged
            self._queue(self.msgs.param_value(t.ids[i], t.values[i], len(t), i), src)

    def _command_result(self, command: int, p1: float):
        d = self.d
        name = self._cmd_names.get(command)
        if name is None:
            return d.MAV_RESULT_UNSUPPORTED, None
        if command == d.MAV_CMD_REQUEST_MESSAGE:
            if int(p1) == d.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
                return d.MAV_RESULT_ACCEPTED, self.msgs.autopilot_version()
            if int(p1) == d.MAVLINK_MSG_ID_HEARTBEAT:
                return d.MAV_RESULT_ACCEPTED, self.msgs.heartbeat(self._mode())
            return d.MAV_RESULT_UNSUPPORTED, None
        if command == d.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            return d.MAV_RESULT_ACCEPTED, self.msgs.autopilot_version()
        if name.startswith(("MAV_CMD_REQUEST_", "MAV_CMD_GET_")):
            return d.MAV_RESULT_UNSUPPORTED, None
        return d.MAV_RESULT_DENIED, None  # nothing outside the bench may command it

    def _on_command(self, src) -> None:
        f = self._r.fields(self._b)
        if not self._for_us(f):
            return
        result, reply = self._command_result(f["command"], f["param1"])
        key = f"{self._cmd_names.get(f['command'], 'MAV_CMD_UNKNOWN')[len('MAV_CMD_'):]}:{self._result_names[result]}"
        self.commands[key] = self.commands.get(key, 0) + 1
        self._queue(self.msgs.command_ack(f["command"], result, self._r.sysid, self._r.compid), src)
        if reply is not None:
            self._queue(reply, src)

    def _on_mission_list(self, src) -> None:
        f = self._r.fields(self._b)
        if self._for_us(f):
            self._queue(self.msgs.mission_count(self._r.sysid, self._r.compid, f.get("mission_type", 0)), src)

    def _on_ftp(self, src) -> None:
        p = self._r.payload(self._b)
        if p[1] not in (0, GCS_SYSTEM_ID):
            self.not_for_us += 1
            return
        op = p[3 + 3]  # payload[3] of the FTP payload (after target_network/system/component)
        ack = op in (1, 2)  # terminate session / reset sessions: nothing to do, acknowledged
        err = FTP_ERR_FILE_NOT_FOUND if op in FTP_NO_FILE_OPS else FTP_ERR_UNKNOWN_COMMAND
        self._queue(self.msgs.ftp_reply(p[3:], self._r.sysid, self._r.compid, ack, err), src)

    def _on_timesync(self, src) -> None:
        f = self._r.fields(self._b)
        if f["tc1"] == 0:
            self._queue(self.msgs.timesync_reply(f["ts1"], time.monotonic_ns()), src)

#!/usr/bin/env python3
"""Summarise an LCM event log recorded by `scripts/obm run ... --record`.

    scripts/lcmlog_summary.py RUN_DIR/bus.lcmlog [--events] [--key KEY_FILE]

Prints, per channel, the number of messages, their total size (envelopes
included) and the message types. A message's type is found from the
fingerprint of its payload (the first 8 bytes after the bus's authenticated
envelope, see docs/design.md), matched against the types of
protocol/lcm/*.lcm as lcm-gen --python computes them; without lcm-gen, or for
a message of no known type, the fingerprint is printed in hex. With --events,
one line per message in time order.

The run's key is gone when the run ends, so envelopes are stripped, not
checked; with --key KEY_FILE (a copy of the run's key) a message whose MAC does
not verify is listed as "unauthenticated" instead of by its type.

Exit status 2, with one line naming the file and the cause, when the file is
missing, unreadable or not an LCM event log.
"""
import glob
import hashlib
import hmac
import importlib
import os
import shutil
import signal
import struct
import subprocess
import sys
import tempfile

EVENT_MAGIC = 0xEDA1DA01
EVENT_HEADER = struct.Struct(">IqqII")  # magic, event number, utime, channel length, data length
# The envelope: magic, sender (16 bytes), sequence (8), HMAC-SHA256 (32), payload.
ENVELOPE_MAGIC = b"OBM1"
MAC_AT, PAYLOAD_AT = 28, 60
SCHEMAS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "protocol", "lcm")


class NotAnEventLog(Exception):
    pass


def events(f, path):
    """(number, utime, channel, data) of every complete event; a log cut
    inside its last event (a run stopped while recording) ends there."""
    offset = 0
    while True:
        head = f.read(EVENT_HEADER.size)
        if not head:
            return
        magic = struct.unpack(">I", head[:4])[0] if len(head) >= 4 else None
        if magic != EVENT_MAGIC and not (magic is None and offset > 0):
            where = "it does not start with an LCM event" if offset == 0 else f"bad event header at byte {offset}"
            raise NotAnEventLog(f"{path}: not an LCM event log ({where})")
        if len(head) < EVENT_HEADER.size:
            print(f"{path}: the last event is cut short at byte {offset}; ignored", file=sys.stderr)
            return
        _, number, utime, channel_len, data_len = EVENT_HEADER.unpack(head)
        channel = f.read(channel_len)
        data = f.read(data_len)
        if len(channel) < channel_len or len(data) < data_len:
            print(f"{path}: the last event is cut short at byte {offset}; ignored", file=sys.stderr)
            return
        offset += EVENT_HEADER.size + channel_len + data_len
        yield number, utime, channel.decode("utf-8", "replace"), data


def type_names():
    """fingerprint (8 bytes) -> 'package.type' for every type of the schemas,
    from the Python code lcm-gen generates; {} when lcm-gen is not there."""
    schemas = sorted(glob.glob(os.path.join(SCHEMAS, "*.lcm")))
    if not schemas or shutil.which("lcm-gen") is None:
        return {}
    names = {}
    with tempfile.TemporaryDirectory(prefix="lcmlog-types-") as out:
        generated = subprocess.run(["lcm-gen", "--python", "--ppath", out, *schemas],
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        if generated.returncode != 0:
            return {}
        sys.path.insert(0, out)
        try:
            for module_file in glob.glob(os.path.join(out, "*", "*_t.py")):
                package = os.path.basename(os.path.dirname(module_file))
                type_name = os.path.basename(module_file)[:-3]
                module = importlib.import_module(f"{package}.{type_name}")
                names[getattr(module, type_name)._get_packed_fingerprint()] = f"{package}.{type_name}"
        finally:
            sys.path.remove(out)
    return names


def payload_of(channel, data, key):
    """The payload inside the envelope; None when `key` is given and the MAC
    does not verify. A message without an envelope (a log recorded before
    the bus had one) is its own payload."""
    if len(data) < PAYLOAD_AT or not data.startswith(ENVELOPE_MAGIC):
        return None if key is not None else data
    if key is not None:
        covered = struct.pack(">I", len(channel.encode())) + channel.encode() + data[:MAC_AT] + data[PAYLOAD_AT:]
        if not hmac.compare_digest(hmac.new(key, covered, hashlib.sha256).digest(), data[MAC_AT:PAYLOAD_AT]):
            return None
    return data[PAYLOAD_AT:]


def read_key(path):
    with open(path, "rb") as f:
        key = f.read()
    if len(key) != 32:
        raise ValueError(f"key file {path} holds {len(key)} bytes, not 32")
    return key


def refused(message):
    """Says `message` on stderr; the exit status of a refused command line or log."""
    print(message, file=sys.stderr)
    return 2


def main(argv):
    args = [a for a in argv[1:] if a != "--events"]
    key = None
    if "--key" in args:
        at = args.index("--key")
        if at + 1 >= len(args):
            return refused(__doc__)
        try:
            key = read_key(args[at + 1])
        except OSError as e:
            return refused(f"lcmlog_summary: cannot read key file {args[at + 1]}: {e.strerror}")
        except ValueError as e:
            return refused(f"lcmlog_summary: {e}")
        del args[at:at + 2]
    if len(args) != 1:
        return refused(__doc__)
    path = args[0]
    names = type_names()
    def kind_of(channel, data):
        if channel == "LCM_SELF_TEST":  # LCM's own loopback check when a process starts
            return "LCM self-test"
        payload = payload_of(channel, data, key)
        if payload is None:
            return "unauthenticated"
        return names.get(payload[:8], payload[:8].hex() if len(payload) >= 8 else "short message")

    per_channel = {}
    first = None
    try:
        with open(path, "rb") as f:
            for number, utime, channel, data in events(f, path):
                first = first if first is not None else utime
                kind = kind_of(channel, data)
                if "--events" in argv:
                    print(f"{(utime - first) / 1e6:10.4f} s  {channel:40s} {len(data):8d} bytes  {kind}")
                count, size, kinds = per_channel.get(channel, (0, 0, {}))
                kinds[kind] = kinds.get(kind, 0) + 1
                per_channel[channel] = (count + 1, size + len(data), kinds)
    except OSError as e:
        return refused(f"lcmlog_summary: cannot read {path}: {e.strerror}")
    except NotAnEventLog as e:
        return refused(f"lcmlog_summary: {e}")
    if not per_channel:
        print(f"{path}: no messages")
        return 0
    if not names:
        print("(lcm-gen is not available: message types shown by fingerprint)")
    print(f"{'channel':40s} {'messages':>9s} {'bytes':>12s}  types (messages)")
    for channel, (count, size, kinds) in sorted(per_channel.items()):
        listed = ", ".join(f"{k} ({n})" for k, n in sorted(kinds.items()))
        print(f"{channel:40s} {count:9d} {size:12d}  {listed}")
    total_messages = sum(c for c, _, _ in per_channel.values())
    total_bytes = sum(s for _, s, _ in per_channel.values())
    print(f"{'total':40s} {total_messages:9d} {total_bytes:12d}")
    return 0


if __name__ == "__main__":
    signal.signal(signal.SIGPIPE, signal.SIG_DFL)  # `| head` ends the listing, not an error
    sys.exit(main(sys.argv))

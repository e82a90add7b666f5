#!/usr/bin/env python3
"""Summarise an LCM event log recorded by `scripts/obm run ... --record`.

    scripts/lcmlog_summary.py RUN_DIR/bus.lcmlog [--events]

Prints, per channel, the number of messages, their total size and the message
types (from the fingerprint of each message, matched against the schemas in
protocol/lcm). With --events, one line per message in time order.
"""
import struct
import sys

EVENT_MAGIC = 0xEDA1DA01


def events(path):
    with open(path, "rb") as f:
        while True:
            head = f.read(28)
            if len(head) < 28:
                return
            magic, number, utime, channel_len, data_len = struct.unpack(">IqqII", head)
            if magic != EVENT_MAGIC:
                raise SystemExit(f"{path}: not an LCM event log (bad magic at event {number})")
            channel = f.read(channel_len).decode("utf-8", "replace")
            data = f.read(data_len)
            yield number, utime, channel, data


def main():
    if len(sys.argv) < 2:
        raise SystemExit(__doc__)
    per_channel = {}
    first = None
    for number, utime, channel, data in events(sys.argv[1]):
        first = first if first is not None else utime
        fingerprint = data[:8].hex() if len(data) >= 8 else "short"
        if "--events" in sys.argv:
            print(f"{(utime - first) / 1e6:10.4f} s  {channel:40s} {len(data):8d} bytes  {fingerprint}")
        count, size, kinds = per_channel.get(channel, (0, 0, set()))
        per_channel[channel] = (count + 1, size + len(data), kinds | {fingerprint})
    print(f"{'channel':40s} {'messages':>9s} {'bytes':>12s}  fingerprints")
    for channel, (count, size, kinds) in sorted(per_channel.items()):
        print(f"{channel:40s} {count:9d} {size:12d}  {len(kinds)}")


if __name__ == "__main__":
    main()

#!/usr/bin/python3
"""Reads NMEA from an emulated serial port with pyserial (Debian python3-serial), a client nobody
on this project wrote. Prints one JSON object per line on stdout:
  {"type": "open", "t_ns": ...}                      port opened
  {"type": "line", "t_first_ns": ..., "t_end_ns": ..., "text": "...", "checksum_ok": bool}
  {"type": "gone", "t_ns": ..., "error": "..."}       pyserial saw the device go away
Times are time.monotonic_ns() = CLOCK_MONOTONIC. t_first_ns is when the read that delivered the
line's first byte returned, t_end_ns when the read with its line feed returned.
Usage: serial_read.py LINK BAUD SECONDS [--reconnect]
"""
import json
import sys
import time

import serial


def nmea_checksum_ok(text):
    # $<body>*HH : XOR of the body's bytes (NMEA 0183), computed here independently.
    if not text.startswith("$") or len(text) < 4 or text[-3] != "*":
        return False
    x = 0
    for ch in text[1:-3].encode("ascii", "replace"):
        x ^= ch
    try:
        return x == int(text[-2:], 16)
    except ValueError:
        return False


def emit(obj):
    sys.stdout.write(json.dumps(obj) + "\n")
    sys.stdout.flush()


def main():
    link, baud, seconds = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
    reconnect = "--reconnect" in sys.argv[4:]
    deadline = time.monotonic() + seconds
    port = None
    buf = b""
    t_first = None
    while time.monotonic() < deadline:
        if port is None:
            try:
                port = serial.Serial(link, baudrate=baud, timeout=0.02)
                emit({"type": "open", "t_ns": time.monotonic_ns()})
                buf, t_first = b"", None
            except (serial.SerialException, OSError):
                if not reconnect:
                    raise
                time.sleep(0.01)
                continue
        try:
            data = port.read(256)
        except (serial.SerialException, OSError) as e:
            emit({"type": "gone", "t_ns": time.monotonic_ns(), "error": str(e)})
            try:
                port.close()
            except Exception:
                pass
            port = None
            if not reconnect:
                break
            continue
        now = time.monotonic_ns()
        for b in data:
            if t_first is None:
                t_first = now
            buf += bytes([b])
            if b == 0x0A:
                text = buf.decode("ascii", "replace").rstrip("\r\n")
                emit({"type": "line", "t_first_ns": t_first, "t_end_ns": now, "text": text,
                      "checksum_ok": nmea_checksum_ok(text)})
                buf, t_first = b"", None
    if port is not None:
        port.close()


if __name__ == "__main__":
    main()

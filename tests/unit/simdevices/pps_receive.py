#!/usr/bin/python3
"""Binds a Unix datagram socket and decodes the simulated PPS datagrams with the layout of
timing/pps_socket.hpp (32 bytes LE: "TPPS", version u8, edge u8, domain u8, flags u8,
sequence u64, stamp_ns i64, reserved u64), decoded here independently with struct.
Prints {"ready": true} once bound, then per datagram
  {"t_recv_ns": ..., "size": n, "magic": "...", "version": v, "edge": e, "domain": d,
   "sequence": s, "stamp_ns": t}
Usage: pps_receive.py PATH SECONDS
"""
import json
import os
import socket
import struct
import sys
import time


def main():
    path, seconds = sys.argv[1], float(sys.argv[2])
    try:
        os.unlink(path)
    except FileNotFoundError:
        pass
    s = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    s.bind(path)
    s.settimeout(0.05)
    sys.stdout.write(json.dumps({"ready": True}) + "\n")
    sys.stdout.flush()
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        try:
            data = s.recv(256)
        except socket.timeout:
            continue
        t = time.monotonic_ns()
        out = {"t_recv_ns": t, "size": len(data)}
        if len(data) == 32:
            magic, ver, edge, dom, flags, seq, stamp, _ = struct.unpack("<4sBBBBQqQ", data)
            out.update({"magic": magic.decode("ascii", "replace"), "version": ver, "edge": edge,
                        "domain": dom, "flags": flags, "sequence": seq, "stamp_ns": stamp})
        sys.stdout.write(json.dumps(out) + "\n")
        sys.stdout.flush()
    s.close()
    os.unlink(path)


if __name__ == "__main__":
    main()

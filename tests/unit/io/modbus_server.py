#!/usr/bin/python3
"""Modbus slave for the io/adc/odometer tests, built on Debian's python3-pymodbus 3.0 (an
implementation nobody on this project wrote).

  modbus_server.py --control FILE --tcp PORT        Modbus TCP on 127.0.0.1:PORT
  modbus_server.py --control FILE --rtu [--baud B]  Modbus RTU on a pty pair; prints
                                                    "PORT <path>" (the client's end) on stdout

The JSON control FILE is re-read whenever it changes, so a test can steer the slave while it
runs:
  "unit": 1                       unit id served (other ids get no answer)
  "input": [..]                   input registers (FC 4) from address 0
  "holding": [..]                 holding registers (FC 3) from address 0, used unless "counters"
  "counters": [{"start": S, "step": D}, ..]
                                  32-bit up-counters in holding registers 2k, 2k+1: the n-th
                                  FC 3 read (n = 0, 1, ..) returns (S + n*D) mod 2^32
  "word_order": "low" | "high"    counters: low word first (ADAM) or high word first (Moxa)
  "stall_s": X                    delay every answer by X s (provokes client timeouts)
  "exception": true               answer every read with exception 2 (illegal data address)
Every read is appended to FILE + ".log" as "fc address count" lines.
"""
import argparse, asyncio, json, os, sys, threading, time, select, tty

from pymodbus.datastore import ModbusServerContext, ModbusSlaveContext
from pymodbus.datastore.store import BaseModbusDataBlock


class Control:
    def __init__(self, path):
        self.path = path
        self.mtime = None
        self.data = {}
        self.reads = 0
        self.lock = threading.Lock()

    def get(self):
        try:
            m = os.stat(self.path).st_mtime_ns
            if m != self.mtime:
                with open(self.path) as f:
                    self.data = json.load(f)
                self.mtime = m
        except (OSError, ValueError):
            pass
        return self.data

    def log(self, fc, address, count):
        with open(self.path + ".log", "a") as f:
            f.write(f"{fc} {address} {count}\n")


class Block(BaseModbusDataBlock):
    def __init__(self, control, fc):
        self.control = control
        self.fc = fc
        self.address = 0
        self.default_value = 0
        self.values = [0] * 256

    def validate(self, address, count=1):
        c = self.control.get()
        if c.get("exception"):
            self.control.log(self.fc, address, count)
            return False
        return 0 <= address and address + count <= 256

    def getValues(self, address, count=1):
        c = self.control.get()
        self.control.log(self.fc, address, count)
        stall = float(c.get("stall_s", 0))
        if stall > 0:
            time.sleep(stall)
        if self.fc == 4:
            regs = list(c.get("input", []))
        elif "counters" in c:
            n = self.control.reads
            self.control.reads += 1
            regs = []
            for k in c["counters"]:
                v = (int(k["start"]) + n * int(k["step"])) % (1 << 32)
                lo, hi = v & 0xFFFF, v >> 16
                regs += [lo, hi] if c.get("word_order", "low") == "low" else [hi, lo]
        else:
            regs = list(c.get("holding", []))
        regs += [0] * (256 - len(regs))
        return regs[address:address + count]

    def setValues(self, address, values):
        pass


def relay(a, b):
    """socat-like byte relay between two pty masters."""
    while True:
        r, _, _ = select.select([a, b], [], [])
        for src, dst in ((a, b), (b, a)):
            if src in r:
                try:
                    data = os.read(src, 4096)
                except OSError:
                    continue
                if data:
                    os.write(dst, data)


def exit_with_parent():
    """A test that crashes must not leave its slave behind (holding the port and ctest's pipes)."""
    parent = os.getppid()
    while True:
        time.sleep(0.2)
        if os.getppid() != parent:
            os._exit(0)


def main():
    threading.Thread(target=exit_with_parent, daemon=True).start()
    ap = argparse.ArgumentParser()
    ap.add_argument("--control", required=True)
    ap.add_argument("--tcp", type=int)
    ap.add_argument("--rtu", action="store_true")
    ap.add_argument("--baud", type=int, default=19200)
    args = ap.parse_args()
    control = Control(args.control)
    unit = int(control.get().get("unit", 1))
    slave = ModbusSlaveContext(ir=Block(control, 4), hr=Block(control, 3), zero_mode=True)
    context = ModbusServerContext(slaves={unit: slave}, single=False)
    if args.tcp:
        from pymodbus.server import StartTcpServer
        StartTcpServer(context=context, address=("127.0.0.1", args.tcp), ignore_missing_slaves=True)
    else:
        asyncio.run(serve_rtu(context, args.baud))


async def serve_rtu(context, baud):
    """RTU on a pty pair. "PORT" is printed only once the server has opened its end: opening a
    serial port flushes its input (pyserial), so a request sent before would be lost."""
    from pymodbus.server import StartAsyncSerialServer
    from pymodbus.transaction import ModbusRtuFramer
    m1, s1 = os.openpty()   # server side
    m2, s2 = os.openpty()   # client side
    for fd in (m1, s1, m2, s2):
        tty.setraw(fd)
    server_path, client_path = os.ttyname(s1), os.ttyname(s2)
    threading.Thread(target=relay, args=(m1, m2), daemon=True).start()
    server = await StartAsyncSerialServer(context=context, framer=ModbusRtuFramer, port=server_path,
                                          baudrate=baud, timeout=0.005, ignore_missing_slaves=True,
                                          defer_start=True)
    await server.start()
    if server.transport is None:
        sys.exit(f"modbus_server: cannot open {server_path}")
    print("PORT", client_path, flush=True)
    await server.serve_forever()


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/python3
"""Polls the emulated ADAM-6017 (FC 4, input registers 0..7) and ADAM-6051 (FC 3, holding
registers 0..7, four 32-bit counters low word first) with pymodbus 3.0 (Debian
python3-pymodbus), a client nobody on this project wrote. Prints {"ready": true}, then one
JSON object per request:
  {"fc": 4, "t0_ns": ..., "t1_ns": ..., "regs": [...]}                 normal answer
  {"fc": 3, ..., "regs": [...], "counters": [c0, c1, c2, c3]}
  {"fc": 4, ..., "exception": code}                                   Modbus exception response
  {"fc": 4, ..., "error": "..."}                                      no answer (timeout) etc.
t0/t1 = time.monotonic_ns() (CLOCK_MONOTONIC) before sending / after the answer.
Usage: modbus_poll.py PORT SECONDS [COUNTER_PORT]  (COUNTER_PORT defaults to PORT)
"""
import json
import sys
import time

from pymodbus.client import ModbusTcpClient
from pymodbus.pdu import ExceptionResponse


def emit(obj):
    sys.stdout.write(json.dumps(obj) + "\n")
    sys.stdout.flush()


def poll(client, fc):
    t0 = time.monotonic_ns()
    out = {"fc": fc, "t0_ns": t0}
    try:
        if fc == 4:
            rr = client.read_input_registers(0, 8, slave=1)
        else:
            rr = client.read_holding_registers(0, 8, slave=1)
    except Exception as e:  # pymodbus raises ConnectionException when it cannot connect
        out["t1_ns"] = time.monotonic_ns()
        out["error"] = type(e).__name__ + ": " + str(e)
        client.close()
        return out
    out["t1_ns"] = time.monotonic_ns()
    if isinstance(rr, ExceptionResponse):
        out["exception"] = rr.exception_code
    elif rr.isError():  # ModbusIOException: no answer within the response timeout
        out["error"] = str(rr)
        client.close()
    else:
        out["regs"] = list(rr.registers)
        if fc == 3:
            r = rr.registers
            out["counters"] = [r[2 * i] + r[2 * i + 1] * 65536 for i in range(4)]
    return out


def main():
    port, seconds = int(sys.argv[1]), float(sys.argv[2])
    port3 = int(sys.argv[3]) if len(sys.argv) > 3 else port
    adc = ModbusTcpClient("127.0.0.1", port=port, timeout=1, retries=0)
    odo = ModbusTcpClient("127.0.0.1", port=port3, timeout=1, retries=0)
    # pymodbus 3.0.0rc1 truncates the constructor's timeout with int() (0.25 -> 0 = a
    # non-blocking connect that fails with EINPROGRESS); set the 0.25 s response timeout after.
    adc.params.timeout = 0.25
    odo.params.timeout = 0.25
    emit({"ready": True})
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        emit(poll(adc, 4))
        emit(poll(odo, 3))
        time.sleep(0.02)
    adc.close()
    odo.close()


if __name__ == "__main__":
    main()

#!/usr/bin/python3
"""Writes the libFuzzer seed corpus for the log reader (tests/data/fuzz/log_reader/) and,
optionally, a small run directory, straight from the byte layout in docs/log-format.md (not from
the C++ encoder): segment header, records of several types, and a few damaged variants.

usage: make_log_seeds.py CORPUS_DIR [RUN_DIR]
"""
import json, os, struct, sys

def crc32c(data, crc=0):
    crc ^= 0xFFFFFFFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = (crc >> 1) ^ 0x82F63B78 if crc & 1 else crc >> 1
    return crc ^ 0xFFFFFFFF

assert crc32c(b"123456789") == 0xE3069283  # the CRC-32C check value

def segment_header(index, version=1):
    body = struct.pack("<IHHIIqI", 0x534C5254, version, 32, index, 0, 1_700_000_000_000_000_000, 0)
    return body + struct.pack("<I", crc32c(body))

UNKNOWN = -(1 << 63)

def record(rtype, source, seq, host_ns, gps_ns, payload, flags=0):
    head = struct.pack("<IHHIIQqq", 0x524C5254, rtype, source, flags, len(payload), seq, host_ns, gps_ns)
    return head + payload + struct.pack("<I", crc32c(head + payload))

def string(s):
    b = s.encode()
    return struct.pack("<I", len(b)) + b

def sample_records():
    recs = []
    nmea = b"$GPZDA,120000.00,12,12,2026,00,00*6A\r\n"
    recs.append(record(1, 1, 0, 1_000_000_000, UNKNOWN, nmea))
    adc = struct.pack("<qH", 160_000, 2) + struct.pack("<ii", 1234, -5) + struct.pack("<dd", 0.5, -0.002)
    recs.append(record(2, 2, 0, 1_001_000_000, 1_450_000_000_000_000_000, adc, flags=1))
    odo = struct.pack("<B", 2) + struct.pack("<QQQQ", 1000, 3, 998, 0)
    recs.append(record(3, 3, 0, 1_002_000_000, UNKNOWN, odo))
    pps = struct.pack("<QBBqq", 17, 1, 2, 1_765_540_800_000_000_123, 2_000)
    recs.append(record(4, 4, 0, 1_003_000_000, UNKNOWN, pps))
    gap = struct.pack("<QQqqB", 5, 500, 1_004_000_000, 1_004_500_000, 1)
    recs.append(record(7, 1, 6, 1_005_000_000, UNKNOWN, gap))
    recs.append(record(8, 0, 0, 1_006_000_000, UNKNOWN, string("km 12.345")))
    status = struct.pack("<BI", 3, 1) + string("read: EIO")
    recs.append(record(9, 2, 1, 1_007_000_000, UNKNOWN, status))
    recs.append(record(10, 0, 1, 1_008_000_000, UNKNOWN, string("trolleyd.toml") + string("[run]\nname = \"x\"\n")))
    recs.append(record(999, 0, 2, 1_009_000_000, UNKNOWN, b"future type"))
    return recs

def main():
    corpus = sys.argv[1]
    os.makedirs(corpus, exist_ok=True)
    recs = sample_records()
    seg = segment_header(0) + b"".join(recs)
    seeds = {
        "clean_segment": seg,
        "header_only": segment_header(3),
        "truncated_tail": seg[:-7],
        "flipped_byte": seg[:100] + bytes([seg[100] ^ 0x10]) + seg[101:],
        "garbage_between": segment_header(0) + recs[0] + b"TRLR\xff\xff\xff\x7f" + b"\x00" * 30 + b"".join(recs[1:]),
        "bad_segment_header": b"\x00" * 32 + b"".join(recs[:3]),
        "single_record_no_header": recs[5],
        "newer_version": segment_header(1, version=9) + recs[5],
    }
    for name, data in seeds.items():
        with open(os.path.join(corpus, name), "wb") as f:
            f.write(data)
    if len(sys.argv) > 2:
        run = sys.argv[2]
        os.makedirs(run, exist_ok=True)
        with open(os.path.join(run, "segment-000000.trl"), "wb") as f:
            f.write(segment_header(0) + b"".join(r for r in recs if struct.unpack_from("<H", r, 4)[0] != 999))
        manifest = {
            "format_version": 1, "run_name": "python-written", "start_unix_ns": 1_765_540_800_000_000_000,
            "start_host_ns": 1_000_000_000, "stop_unix_ns": 1_765_540_810_000_000_000, "stop_host_ns": 1_010_000_000,
            "software_version": "make_log_seeds.py", "host_name": "test",
            "sources": [{"id": 0, "name": "daemon", "kind": "daemon"}, {"id": 1, "name": "gnss", "kind": "nmea"},
                        {"id": 2, "name": "adc0", "kind": "modbus-adc"}, {"id": 3, "name": "odo", "kind": "counter"},
                        {"id": 4, "name": "pps", "kind": "pps"}],
            "interrupted": False, "stop_reason": "closed",
            "segments": [{"file": "segment-000000.trl", "records": len(recs) - 1, "bytes": 0}],
        }
        with open(os.path.join(run, "manifest.json"), "w") as f:
            json.dump(manifest, f, indent=2)

if __name__ == "__main__":
    main()

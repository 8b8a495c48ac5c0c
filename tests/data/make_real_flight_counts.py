"""Counts the records of the 16 real flight logs in
../shared/data/real-flight-logs/ (beside the checkout) with the
autopilots' own Python readers, for tests/real_flight_logs.rs: per message
name with pymavlink's DFReader (ArduPilot DataFlash, FMT records included,
as its recv_msg() returns them), per topic with pyulog (PX4 ULog, `name` or
`name[multi_id]` for multi_id > 0), the ULog's dropouts and duration.

usage: python3 tests/data/make_real_flight_counts.py > tests/data/real_flight_logs_counts.json
(in a venv with `pip install pymavlink pyulog`)
"""
import json
import os
import sys

DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)),
                   "..", "..", "..", "shared", "data", "real-flight-logs")


sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import read_onboard  # noqa: E402  the readers tests/python_readers.rs uses


def dataflash(path):
    return {"format": "dataflash", "by_type": read_onboard.dataflash(path)["counts"]}


def ulog(path):
    u = read_onboard.ulog(path)
    return {
        "format": "ulog",
        "by_type": u["topics"],
        "dropouts": u["dropouts"],
        "duration_s": u["duration_s"],
    }


def main():
    from importlib.metadata import version

    out = {
        "readers": {"pymavlink": version("pymavlink"), "pyulog": version("pyulog")},
        "logs": {},
    }
    for name in sorted(os.listdir(DIR)):
        path = os.path.join(DIR, name)
        if name.lower().endswith(".bin"):
            out["logs"][name] = dataflash(path)
        elif name.endswith(".ulg"):
            out["logs"][name] = ulog(path)
    json.dump(out, sys.stdout, indent=1, sort_keys=True)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()

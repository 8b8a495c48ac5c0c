"""Reads onboard logs with the autopilots' own Python readers and prints
what tests/python_readers.rs compares with massest's reading: pyulog for
ULog (records per topic, duration, dropouts, the first and last
sensor_combined samples), pymavlink's DFReader for DataFlash (records per
message name, the first and last IMU samples).

usage: read_onboard.py ulog FILE | dataflash FILE
"""
import contextlib
import json
import sys


def ulog(path):
    from pyulog import ULog

    u = ULog(path)
    topics = {}
    imu = None
    for d in u.data_list:
        key = d.name if d.multi_id == 0 else "%s[%d]" % (d.name, d.multi_id)
        topics[key] = topics.get(key, 0) + len(d.data["timestamp"])
        if d.name == "sensor_combined" and d.multi_id == 0:
            rows = []
            for i in (0, len(d.data["timestamp"]) - 1):
                rows.append([int(d.data["timestamp"][i])]
                            + [float(d.data["gyro_rad[%d]" % k][i]) for k in range(3)]
                            + [float(d.data["accelerometer_m_s2[%d]" % k][i]) for k in range(3)])
            imu = rows
    return {
        "topics": topics,
        "duration_s": (u.last_timestamp - u.start_timestamp) / 1e6,
        "dropouts": len(u.dropouts),
        "corrupt": bool(u.file_corruption),
        "imu": imu,
    }


def dataflash(path):
    from pymavlink import DFReader

    r = DFReader.DFReader_binary(path, zero_time_base=True)
    counts = {}
    imu = []
    while True:
        m = r.recv_msg()
        if m is None:
            break
        t = m.get_type()
        counts[t] = counts.get(t, 0) + 1
        if t == "IMU":
            # TimeUS, or TimeMS in ArduCopter 3.2 and 3.3
            t = m.TimeUS if "TimeUS" in m.get_fieldnames() else m.TimeMS * 1000
            row = [int(t), m.GyrX, m.GyrY, m.GyrZ, m.AccX, m.AccY, m.AccZ]
            if not imu:
                imu.append(row)
            last = row
    if imu:
        imu.append(last)
    return {"counts": counts, "imu": imu}


if __name__ == "__main__":
    kind, path = sys.argv[1], sys.argv[2]
    # the readers print their warnings on stdout: keep it for the JSON
    with contextlib.redirect_stdout(sys.stderr):
        out = ulog(path) if kind == "ulog" else dataflash(path)
    print(json.dumps(out))

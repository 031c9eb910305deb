#!/usr/bin/env python3
"""Writes the seed corpora of the fuzz targets (tests/fuzz/corpus/<target>/seed-*).

Run from the repository root after changing a format; the outputs are
committed. Inputs that fuzzing found are kept beside them as crash-* files.
Terrain map seeds are written with 512-byte SQLite pages to stay small.
"""
import json
import math
import os
import sqlite3
import struct
import zlib

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CORPUS = os.path.join(ROOT, "tests", "fuzz", "corpus")


def out(target, name, data):
    d = os.path.join(CORPUS, target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, "seed-" + name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


# ---- terrain map databases (schema of common/map/map_store.cpp) -------------
SCHEMA = """
CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE nodes(id INTEGER PRIMARY KEY, east_m REAL NOT NULL, north_m REAL NOT NULL);
CREATE TABLE segments(id INTEGER PRIMARY KEY, start_node INTEGER NOT NULL, end_node INTEGER NOT NULL,
  length_m REAL NOT NULL, spacing_m REAL NOT NULL, reverse INTEGER, name TEXT NOT NULL,
  polyline BLOB NOT NULL, polyline_crc32 INTEGER NOT NULL);
CREATE TABLE profiles(segment_id INTEGER NOT NULL, kind TEXT NOT NULL CHECK(kind IN ('pitch','roll')),
  sample_count INTEGER NOT NULL, samples BLOB NOT NULL, crc32 INTEGER NOT NULL,
  PRIMARY KEY(segment_id, kind));
"""


def map_db(name, nodes, segments, version="1", fmt="terraloc-map"):
    """segments: (start, end, polyline [(x, y)], pitch [deg], roll [deg] or None, reverse or None)."""
    path = os.path.join(CORPUS, "fuzz_map_db", "seed-" + name)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    if os.path.exists(path):
        os.remove(path)
    db = sqlite3.connect(path)
    db.execute("PRAGMA page_size=512")
    db.execute("PRAGMA journal_mode=OFF")
    db.executescript(SCHEMA)
    total = 0.0
    for i, (a, b, poly, pitch, roll, rev) in enumerate(segments):
        length = sum(math.dist(poly[k - 1], poly[k]) for k in range(1, len(poly)))
        total += length
        pb = b"".join(struct.pack("<dd", x, y) for x, y in poly)
        db.execute("INSERT INTO segments VALUES(?,?,?,?,?,?,?,?,?)",
                   (i, a, b, length, length / (len(pitch) - 1), rev, f"seg{i}", pb, zlib.crc32(pb)))
        for kind, v in (("pitch", pitch), ("roll", roll)):
            if v is None:
                continue
            vb = struct.pack("<%df" % len(v), *v)
            db.execute("INSERT INTO profiles VALUES(?,?,?,?,?)", (i, kind, len(v), vb, zlib.crc32(vb)))
    for i, (x, y) in enumerate(nodes):
        db.execute("INSERT INTO nodes VALUES(?,?,?)", (i, x, y))
    meta = {"format": fmt, "schema_version": version, "origin_lat_deg": "40.8631116",
            "origin_lon_deg": "-77.835044", "origin_height_m": "335.9", "spacing_m": "0.5",
            "node_count": str(len(nodes)), "segment_count": str(len(segments)),
            "total_length_m": repr(total), "created_utc": "2026-01-01T00:00:00Z",
            "created_by": "tests/fuzz/make_seeds.py", "description": "fuzz seed"}
    db.executemany("INSERT INTO meta VALUES(?,?)", meta.items())
    db.commit()
    db.execute("VACUUM")
    db.close()


def pitch_profile(n, amp=2.0):
    return [amp * math.sin(0.3 * k) for k in range(n)]


def write_maps():
    line = [(0.0, 0.0), (10.0, 0.0), (20.0, 5.0)]
    map_db("one-segment-with-roll.db", [(0.0, 0.0), (20.0, 5.0)],
           [(0, 1, line, pitch_profile(22), [0.1 * k for k in range(22)], None)])
    back = list(reversed(line))
    p = pitch_profile(12)
    map_db("two-way.db", [(0.0, 0.0), (20.0, 5.0)],
           [(0, 1, line, p, None, 1), (1, 0, back, [-x for x in reversed(p)], None, 0)])
    square = [(0.0, 0.0), (30.0, 0.0), (30.0, 30.0), (0.0, 30.0)]
    segs = []
    for i in range(4):
        a, b = square[i], square[(i + 1) % 4]
        segs.append((i, (i + 1) % 4, [a, b], pitch_profile(7, 1.0 + i), None, None))
    map_db("loop-of-four.db", square, segs)
    map_db("schema-version-2.db", [(0.0, 0.0), (20.0, 5.0)],
           [(0, 1, line, pitch_profile(5), None, None)], version="2")
    # An SQLite file that is not a map.
    path = os.path.join(CORPUS, "fuzz_map_db", "seed-not-a-map.db")
    if os.path.exists(path):
        os.remove(path)
    db = sqlite3.connect(path)
    db.execute("PRAGMA page_size=512")
    db.execute("CREATE TABLE t(x)")
    db.commit()
    db.close()


# ---- survey CSV (common/map/survey_import.cpp) ------------------------------
def write_surveys():
    # The LTI drive lives in ../shared/data (public data, not the project's);
    # the committed corpus keeps its excerpt when it is absent here.
    lti = os.path.join(ROOT, "..", "shared", "data", "lti-test-track", "drive1.csv")
    if os.path.exists(lti):
        with open(lti) as f:
            lines = f.read().splitlines()
        out("fuzz_survey_csv", "lti-drive1-excerpt.csv", "\n".join(lines[:1] + lines[1:90]) + "\n")
    rows = ["# measured attitude", "t_s,lat_deg,lon_deg,elev_m,pitch_deg,roll_deg"]
    for k in range(40):
        rows.append(f"{0.1 * k:.1f},{40.8631116 + 1e-5 * k:.7f},{-77.835044 + 5e-6 * k:.7f},"
                    f"{335.9 + 0.02 * k:.2f},{0.5 * math.sin(k / 5):.3f},{'' if k % 7 == 0 else '0.2'}")
    out("fuzz_survey_csv", "with-attitude.csv", "\r\n".join(rows) + "\r\n")
    rows = ["t_s,lat_deg,lon_deg,elev_m"]
    for k in range(30):
        t = 0.1 * k + (3.0 if k >= 15 else 0.0)  # a 3 s GPS gap while moving
        rows.append(f"{t:.1f},{40.8631116 + 2e-5 * k:.7f},-77.8350440,{335.9:.1f}")
    out("fuzz_survey_csv", "gap.csv", "\n".join(rows) + "\n")


# ---- gyro logs (common/io/gyro_log.cpp); byte 0 = options -------------------
def write_gyro_logs():
    rows = ["# rate log", "t_s,rate_dps,attitude_deg"]
    for k in range(16):
        rows.append(f"{0.01 * k:.2f},{0.001 * ((k * 7) % 5 - 2):.4f},{0.05 * k:.3f}")
    text = "\n".join(rows) + "\n"
    out("fuzz_gyro_log", "t_s-rate.csv", b"\x00" + text.encode())
    out("fuzz_gyro_log", "attitude-column.csv", b"\x01" + text.encode())
    only = "rate_dps\n" + "".join(f"+{0.01 * k:.3f}\n" for k in range(12))
    out("fuzz_gyro_log", "fixed-rate.csv", b"\x06" + only.encode())


# ---- attitude logs (common/io/attitude_log.cpp, terraloc replay) -----------
def write_attitude_logs():
    rows = ["t_s,pitch_deg,roll_deg,yaw_deg,speed_mps"]
    for k in range(12):
        rows.append(f"{10 + 0.01 * k:.2f},{0.3 * math.sin(k / 3):.4f},{'' if k % 4 == 0 else '0.1'},45,8.5")
    out("fuzz_attitude_log", "full.csv", "\n".join(rows) + "\n")
    out("fuzz_attitude_log", "minimal-crlf.csv", "pitch_deg,t_s\r\n0.5,1\r\n+0.25,1.01\r\n\r\n-1e-3,1.02\r\n")


# ---- sensor catalog (common/sensor/sensor_catalog.cpp) ----------------------
def write_catalogs():
    with open(os.path.join(ROOT, "common", "data", "sensors.json")) as f:
        builtin = json.load(f)
    small = {"sensors": builtin["sensors"][:2]}
    out("fuzz_sensor_catalog", "builtin-excerpt.json", json.dumps(small, indent=1))
    out("fuzz_sensor_catalog", "user.json", json.dumps({"sensors": [
        {"name": "My IMU", "grade": "MEMS", "N": 0.1, "B": 0.01, "Tc": 50, "K": 0.0001,
         "price_usd": None, "source": "datasheet", "assumed": ["Tc"]}]}))


# ---- server configuration (server/server_config.cpp); byte 0: 0 JSON, 1 YAML --
def write_configs():
    cfg = {"map": "builtin", "status_interval_s": 10, "server_id": "fuzz",
           "http": {"enabled": True, "address": "127.0.0.1", "port": 8642},
           "dds": {"vendor": "fastdds", "domain": 7, "history_depth": 1000, "control_depth": 16,
                   "writer_max_instances": 500, "take_batch": 512},
           "sessions": {"workers": 2, "queue_capacity": 16384, "inactivity_timeout_s": 30.0,
                        "open_on_first_sample": True, "default_sensor": "HG1700",
                        "default_mode": "direct", "default_rate_hz": 100.0},
           "tracker": {"estimate_bias": False, "use_roll": True, "nis_gate": 16.0,
                       "max_hypotheses": 8, "tracking_sigma_m": 3.0, "relocate_radius_m": 50.0}}
    out("fuzz_server_config", "full.json", b"\x00" + json.dumps(cfg, indent=2).encode())
    yaml = ("map: builtin\nserver_id: 'edge-1'\ndds:\n  vendor: cyclone\n  domain: 9\n"
            "sessions:\n  workers: 2\n  inactivity_timeout_s: 12.5\n  default_sensor: Landmark30\n"
            "  default_mode: strapdown\ntracker:\n  estimate_bias: true\nhttp: {enabled: false, port: 0}\n")
    out("fuzz_server_config", "sessions.yaml", b"\x01" + yaml.encode())
    # Aliases (docs/RELIABILITY.md, "Bad input"): shared, self-containing, a
    # "billion laughs", YAML's non-finite floats, and JSON nested past the limit.
    out("fuzz_server_config", "alias-shared.yaml",
        b"\x01defaults: &in {max_gap_s: 12, rate_burst_s: 2}\ninput: *in\n")
    out("fuzz_server_config", "alias-cycle.yaml", b"\x01a: &a [*a]\nb: &b {x: *b}\n")
    laughs = "l0: &l0 [x, x, x, x, x, x, x, x, x]\n" + "".join(
        "l%d: &l%d [%s]\n" % (i, i, ", ".join(["*l%d" % (i - 1)] * 9)) for i in range(1, 9))
    out("fuzz_server_config", "alias-laughs.yaml", b"\x01" + laughs.encode())
    out("fuzz_server_config", "nonfinite.yaml", b"\x01status_interval_s: .nan\ninput:\n  max_gap_s: -.inf\n")
    out("fuzz_server_config", "deep.json", b"\x00" + b"[" * 200 + b"]" * 200)


# ---- CDR payloads of the IDL types (XCDR1, little-endian) -------------------
class Cdr:
    def __init__(self):
        self.b = bytearray()

    def _align(self, n):
        while len(self.b) % n:
            self.b.append(0)

    def put(self, fmt, v):
        n = struct.calcsize("<" + fmt)
        self._align(n)
        self.b += struct.pack("<" + fmt, v)
        return self

    def string(self, s):
        raw = s.encode() + b"\0"
        self.put("I", len(raw))
        self.b += raw
        return self


def cdr_types():
    """(selector, name, body) for every type, in the order of the fuzz targets' switch."""
    sample = (Cdr().string("vehicle-0").put("d", 12.5).put("Q", 42).put("d", 0.1).put("d", -0.8)
              .put("d", 90.0).put("?", True).put("d", 8.3).put("?", True).put("d", 0.01)
              .put("d", 0.02).put("d", 0.03).put("?", False))
    control = (Cdr().string("vehicle-0").put("B", 0).string("HG1700").put("d", 0.0).put("d", 0.0)
               .put("d", 100.0).put("B", 0).put("d", 100.0).put("d", 12.0).put("Q", 7).put("?", True)
               .put("I", 2).put("d", 10.0).put("d", 5.0).put("d", 8.0).put("d", 2.0))
    control.put("I", 3)
    for seg in (2, 5, 9):
        control.put("I", seg)
    command = (Cdr().string("vehicle-0").put("Q", 1).put("B", 3).put("I", 0xFFFFFFFF).put("d", 0.0)
               .put("d", 5.0).put("d", 0.0).put("d", 2.0).put("Q", 1).put("d", 5.0))
    estimate = Cdr().string("vehicle-0").put("B", 0).put("d", 12.5).put("Q", 42).put("B", 0).put("I", 3)
    for v in (10.0, 1.0, 8.0, 0.5, 100.0, 200.0, 40.86, -77.83):
        estimate.put("d", v)
    estimate.put("B", 1).put("d", 0.7)
    status = Cdr().string("vehicle-0").string("server-1").string("HG1700").put("?", True).put("B", 1)
    status.put("I", 3)
    for v in (10.0, 1.0, 8.0, 100.0, 200.0):
        status.put("d", v)
    for v in (100, 90, 5, 5):
        status.put("Q", v)
    for v in (12.5, 0.0002, 0.0):
        status.put("d", v)
    ack = Cdr().string("vehicle-0").put("Q", 1).put("?", False).string("unknown vehicle 'vehicle-0'")
    return [(0, "AttitudeSample", sample), (1, "SessionControl", control), (2, "SessionCommand", command),
            (3, "PositionEstimate", estimate), (4, "SessionStatus", status), (5, "CommandAck", ack)]


def write_cdr():
    for sel, name, body in cdr_types():
        # Fast DDS: selector, then the payload with its CDR_LE encapsulation header.
        out("fuzz_cdr_fastdds", name + ".cdr", bytes([sel]) + b"\x00\x01\x00\x00" + bytes(body.b))
        # Cyclone: selector (bit 3 = byte-swapped), then the body.
        out("fuzz_cdr_cyclone", name + ".cdr", bytes([sel]) + bytes(body.b))


# ---- hostile inputs (issue 21): BOM, over-long fields, jumps, huge values ---
BOM = "\ufeff"


def write_hostile():
    survey = ["t_s,lat_deg,lon_deg,elev_m"] + [
        f"{0.1 * k:.1f},{40 + k * 1.0 / 111030:.8f},-77.0,300.0" for k in range(40)]
    out("fuzz_survey_csv", "bom.csv", BOM + "\n".join(survey) + "\n")
    long_field = list(survey)
    long_field[5] = long_field[5].rsplit(",", 1)[0] + "," + "9" * 4200
    out("fuzz_survey_csv", "long-field.csv", "\n".join(long_field) + "\n")
    lat, jumps = 40.0, ["t_s,lat_deg,lon_deg,elev_m"]
    for k in range(40):  # 25-160 m every 0.1 s: no road vehicle
        lat += (25 + (k * 37) % 136) / 111030
        jumps.append(f"{0.1 * k:.1f},{lat:.8f},-77.0,300.0")
    out("fuzz_survey_csv", "jumps.csv", "\n".join(jumps) + "\n")
    gyro = "t_s,rate_dps\n" + "".join(f"{0.01 * k:.2f},{0.001 * (k % 5):.3f}\n" for k in range(40))
    out("fuzz_gyro_log", "bom.csv", b"\x00" + (BOM + gyro).encode())
    huge = "t_s,rate_dps\n" + "".join(f"{0.01 * k:.2f},{'-' if k % 2 else ''}1e200\n" for k in range(40))
    out("fuzz_gyro_log", "huge-rates.csv", b"\x00" + huge.encode())
    out("fuzz_gyro_log", "long-field.csv", b"\x00" + (gyro + "0.40," + "x" * 4200 + "\n").encode())
    out("fuzz_attitude_log", "bom-bounds.csv",
        BOM + "t_s,pitch_deg,roll_deg,speed_mps\r\n1,0.5,,8\r\n1.1,nan,1,8\r\n1.2,91,0,1e200\r\n")


if __name__ == "__main__":
    write_hostile()
    write_maps()
    write_surveys()
    write_gyro_logs()
    write_attitude_logs()
    write_catalogs()
    write_configs()
    write_cdr()

#!/usr/bin/env python3
"""A plant in Python: the design's discrete plant, exported by `hinf plant --json`,
in lockstep against `controller-node` over iceoryx2.

It follows the export's order of operations, so its samples equal
`hinf run --mode lockstep`'s run.csv bit for bit. Arguments default to the
environment `hinf run --plant-cmd` sets (HINF_PLANT_JSON, HINF_RUN_ID,
HINF_IOX2_CONFIG, HINF_STEPS, HINF_MODE, HINF_OUT). Exit statuses are those of
plant-sim: 0 done, 2 invalid input, 3 controller lost or never came,
4 incompatible controller, 6 run id taken, 1 anything else.
"""

import argparse
import json
import math
import os
import sys
import time

import wire
from wire import Actuation, Hello, Measurement

# How long to wait for a first acceptable hello, s (plant-sim's --hello-timeout default).
HELLO_TIMEOUT_S = 20.0
# How often to look for a hello meanwhile, s (plant-sim's HELLO_POLL).
HELLO_POLL_S = 0.001
# Lockstep: the longest silence of a controller before this plant gives up, s
# (plant-sim's lockstep timeout, 2 s, plus its stall limit, 10 s).
ANSWER_TIMEOUT_S = 12.0
# The records' columns, as run.csv (hinf_loop::records::HEADER).
CSV_HEADER = "k,t,r,y,u,status"
# The partial sums of nalgebra's dot product of long vectors.
DOT_LANES = 8


def env_or(name, default=None):
    """The environment variable `name`, or `default` when unset or empty."""
    v = os.environ.get(name)
    return v if v else default


def dot(c, x):
    """nalgebra's dot product of two dynamic vectors, operation for operation."""
    n = len(c)
    res = 0.0
    i = 0
    acc = [0.0] * DOT_LANES
    while n - i >= DOT_LANES:
        for m in range(DOT_LANES):
            acc[m] += c[i + m] * x[i + m]
        i += DOT_LANES
    res += acc[0] + acc[4]
    res += acc[1] + acc[5]
    res += acc[2] + acc[6]
    res += acc[3] + acc[7]
    for j in range(i, n):
        res += c[j] * x[j]
    return res


class Plant:
    """The export's plant: x[k+1] = Φx + Γ_prev·w[k−N−1] + Γ_now·w[k−N], y = C·x + n."""

    def __init__(self, export):
        m = export["model"]
        self.ts = export["ts"]
        self.phi = m["phi"]
        self.gamma_now = m["gamma_now"]
        self.gamma_prev = m["gamma_prev"]
        self.c = m["c"]
        self.x = list(export["initial_state"])
        self.line = list(export["initial_inputs"])
        self.noise = export["noise"]
        self.load_step = export["load"]["step"]
        self.load_time = export["load"]["time"]
        self.reference = export["reference"]
        self.k = 0
        self.y = self.noise[0]

    def time(self):
        """t = k·ts."""
        return float(self.k) * self.ts

    def step(self, u):
        """Apply u[k] over [k·ts, (k+1)·ts) and advance to k+1."""
        d = self.load_step if self.time() >= self.load_time else 0.0
        self.line.append(u + d)
        w_prev, w_now = self.line[0], self.line[1]
        del self.line[0]
        n = len(self.x)
        new = []
        for i in range(n):
            row = self.phi[i]
            s = row[0] * self.x[0]
            for j in range(1, n):
                s = row[j] * self.x[j] + s
            s = s + self.gamma_prev[i] * w_prev
            s = s + self.gamma_now[i] * w_now
            new.append(s)
        self.x = new
        self.k += 1
        self.y = dot(self.c, self.x) + self.noise[self.k]


def refusal_of(hello, ts, identity):
    """The refusal code for a hello this plant cannot admit, or None."""
    if hello.version != wire.PROTOCOL_VERSION:
        return wire.REFUSAL_VERSION
    if not wire.same_period(hello.ts, ts):
        return wire.REFUSAL_PERIOD
    if hello.plant_identity not in (wire.NO_IDENTITY, identity):
        return wire.REFUSAL_IDENTITY
    return None


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plant-json", default=env_or("HINF_PLANT_JSON"),
                    help="`hinf plant FILE --json`'s output (env HINF_PLANT_JSON)")
    ap.add_argument("--run-id", default=env_or("HINF_RUN_ID"), help="the run id (env HINF_RUN_ID)")
    ap.add_argument("--iox2-config", default=env_or("HINF_IOX2_CONFIG"),
                    help="the domain's iceoryx2.toml (env HINF_IOX2_CONFIG)")
    ap.add_argument("--steps", type=int, default=env_or("HINF_STEPS"),
                    help="samples to run (env HINF_STEPS; default: the export's)")
    ap.add_argument("--mode", default=env_or("HINF_MODE", "lockstep"),
                    help="only lockstep (env HINF_MODE)")
    default_csv = os.path.join(os.environ["HINF_OUT"], "plant.csv") if env_or("HINF_OUT") else None
    ap.add_argument("--csv", default=default_csv,
                    help="write the records here (default: $HINF_OUT/plant.csv)")
    a = ap.parse_args()
    missing = [n for n, v in (("--plant-json", a.plant_json), ("--run-id", a.run_id),
                              ("--iox2-config", a.iox2_config)) if not v]
    if missing:
        print(f"plant.py: give {', '.join(missing)} (or run it under hinf run --plant-cmd)",
              file=sys.stderr)
        return wire.EXIT_INVALID
    if a.mode != "lockstep":
        print(f"plant.py: mode {a.mode!r}: this example runs in lockstep only", file=sys.stderr)
        return wire.EXIT_INVALID
    with open(a.plant_json, encoding="utf-8") as f:
        export = json.load(f)
    steps = int(a.steps) if a.steps is not None else export["steps"]
    if steps > export["steps"]:
        print(f"plant.py: --steps {steps} is more than the export's {export['steps']} "
              "(its noise table): export with hinf plant --steps", file=sys.stderr)
        return wire.EXIT_INVALID
    plant = Plant(export)
    ts = plant.ts
    identity = int(export["plant_identity"], 16)

    run = wire.Run(a.iox2_config, a.run_id, f"plant-{a.run_id}")
    try:
        measurements = run.y.publisher_builder().create()
    except Exception as e:  # iceoryx2 raises its PublisherCreateError
        print(f"plant.py: run id {a.run_id} is taken: another plant sends its measurements ({e})",
              file=sys.stderr)
        return wire.EXIT_RUN_TAKEN
    actuations = run.u.subscriber_builder().buffer_size(1).create()
    hellos = run.hello.subscriber_builder().buffer_size(1).create()
    y_ready = run.y_ready.notifier_builder().create()
    u_ready = run.u_ready.listener_builder().create()
    nonce = wire.fresh_nonce()
    pid = os.getpid()

    def refuse(h, code):
        m = Measurement(version=wire.PROTOCOL_VERSION, status=wire.REJECTED, reason=code,
                        pid=pid, session=h.session, plant=nonce, ts=ts)
        measurements.send_copy(m)
        if h.flags & wire.HELLO_EVENT_WAKE:
            y_ready.notify()
        print(f"plant.py: refused controller pid {h.pid} "
              f"({wire.REFUSAL_NAMES.get(code, 'other')}); this run goes on", file=sys.stderr)

    # Handshake: the first acceptable hello binds this plant to its session.
    refused = set()
    give_up = time.monotonic() + HELLO_TIMEOUT_S
    link = None
    while link is None:
        h = wire.take(hellos, Hello)
        if h is None:
            if time.monotonic() > give_up:
                print(f"plant.py: no controller announced itself within {HELLO_TIMEOUT_S} s",
                      file=sys.stderr)
                return wire.EXIT_INCOMPATIBLE if refused else wire.EXIT_PEER_LOST
            time.sleep(HELLO_POLL_S)
            continue
        if h.session == 0:
            continue
        code = refusal_of(h, ts, identity)
        if code is None:
            link = h
        else:
            if h.session not in refused:
                refused.add(h.session)
            refuse(h, code)
    events = bool(link.flags & wire.HELLO_EVENT_WAKE)
    base = wire.LOCKSTEP | wire.EVENT_WAKE

    out = open(a.csv, "w", encoding="utf-8") if a.csv else None
    if out:
        out.write(CSV_HEADER + "\n")
    u_applied = 0.0
    for k in range(steps):
        # While bound, every other session is a second controller: refused.
        while (h := wire.take(hellos, Hello)) is not None:
            if h.session not in (0, link.session):
                refuse(h, wire.REFUSAL_RUN_TAKEN)
        t, r, y = plant.time(), plant.reference, plant.y
        status = base
        measurements.send_copy(Measurement(
            version=wire.PROTOCOL_VERSION, status=status, reason=0, pid=pid, seq=k,
            session=link.session, plant=nonce, t=t, ts=ts, y=y, r=r, u_applied=u_applied))
        if events:
            y_ready.notify()
        answer = None
        until = time.monotonic() + ANSWER_TIMEOUT_S
        while answer is None:
            a_ = wire.take(actuations, Actuation)
            if a_ is None:
                if time.monotonic() > until:
                    print(f"plant.py: controller lost at k = {k}: no answer for "
                          f"{ANSWER_TIMEOUT_S} s", file=sys.stderr)
                    return wire.EXIT_PEER_LOST
                wire.wait(u_ready, wire.MAX_EVENT_WAIT_MS)
                continue
            if (a_.version != wire.PROTOCOL_VERSION or a_.session != link.session
                    or a_.plant != nonce):
                continue
            if a_.status & wire.REFUSED:
                name = wire.REFUSAL_NAMES.get(a_.reason, "other")
                print(f"plant.py: the controller refused this plant ({name})", file=sys.stderr)
                return (wire.EXIT_RUN_TAKEN if a_.reason == wire.REFUSAL_RUN_TAKEN
                        else wire.EXIT_INCOMPATIBLE)
            if a_.seq == k:
                answer = a_
        # A NaN or infinite u never reaches the plant: hold the last one.
        safe = not math.isfinite(answer.u)
        u = u_applied if safe else answer.u
        row_status = status | (wire.SAFE_ACTUATION if safe else 0)
        if out:
            out.write(f"{k},{t!r},{r!r},{y!r},{u!r},{row_status}\n")
        plant.step(u)
        u_applied = u
    measurements.send_copy(Measurement(
        version=wire.PROTOCOL_VERSION, status=base | wire.FINAL, pid=pid, seq=steps,
        session=link.session, plant=nonce, ts=ts))
    if events:
        y_ready.notify()
    if out:
        out.close()
    return wire.EXIT_DONE


if __name__ == "__main__":
    sys.exit(main())

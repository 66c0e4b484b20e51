#!/usr/bin/env python3
"""A controller in Python: the f64 law of a coefficient set (`hinf inspect BLOB --json`)
against `plant-sim` in lockstep over iceoryx2.

The law is u = clamp(C0(z)·e), e = (r − y) − (ŷ − ŷ_delayed) for a Smith set
(ŷ = G0(z)·u, ŷ_delayed[k] = ŷ[k − delay_samples]; integer model delays
only), e = r − y otherwise; every cascade is gain × sections in direct form I.
controller-core runs the same law in another arrangement (increment form,
integrator as feedback), so the plant's y agrees with `hinf simulate --discrete`
of the design in f64 to about 1e-13, not bit for bit.
Exit statuses are controller-node's: 0 the plant ended the run, 2 invalid input,
3 plant lost or never came, 4 incompatible plant, 6 run id taken, 1 anything else.
"""

import argparse
import json
import os
import sys
import time

import wire
from wire import Actuation, Hello, Measurement

# How often the hello is repeated until the plant answers, s (controller-node's HELLO_INTERVAL).
HELLO_INTERVAL_S = 0.005
# How long to look for a plant, s (controller-node's --hello-timeout default).
HELLO_TIMEOUT_S = 20.0
# Lockstep: the longest silence of the plant before this controller gives up, s
# (controller-node's lockstep timeout, 2 s, plus its stall limit, 10 s).
PLANT_TIMEOUT_S = 12.0
# Measurements the subscriber holds (hinf_wire::transport::MEASUREMENT_QUEUE).
MEASUREMENT_QUEUE = 8
CSV_HEADER = "k,t,r,y,u,status"


class Cascade:
    """gain × Π sections [b0, b1, b2, a1, a2] (H = (b0 + b1 z⁻¹ + b2 z⁻²)/(1 + a1 z⁻¹ + a2 z⁻²)), DF1."""

    def __init__(self, c):
        self.gain = c["gain"]
        self.sections = [list(s) for s in c["sections"]]
        self.state = [[0.0, 0.0, 0.0, 0.0] for _ in self.sections]  # x1, x2, y1, y2

    def step(self, x):
        """One sample through the cascade."""
        v = self.gain * x
        for (b0, b1, b2, a1, a2), st in zip(self.sections, self.state):
            x1, x2, y1, y2 = st
            y = b0 * v + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2
            st[:] = [v, x1, y, y1]
            v = y
        return v

    def peek(self):
        """This sample's output before its input is known: exact for a cascade whose first
        section has b0 = 0 (a strictly proper model, as ZOH gives): the input's effect
        starts a sample later."""
        v = 0.0
        for (b0, b1, b2, a1, a2), (x1, x2, y1, y2) in zip(self.sections, self.state):
            v = b0 * v + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2
        return v


class Law:
    """The set's law: plain feedback or the Smith predictor (integer model delay)."""

    def __init__(self, s):
        self.u_min, self.u_max = s["u_min"], s["u_max"]
        self.c0 = Cascade(s["controller"])
        smith = s.get("smith")
        self.model = None
        if smith is not None:
            if smith.get("delayed_model") is not None:
                raise ValueError("a fractional model delay (delayed_model): "
                                 "this example runs integer model delays only")
            self.model = Cascade(smith["model"])
            if self.model.sections and self.model.sections[0][0] != 0.0:
                raise ValueError("the Smith model's first section has b0 ≠ 0: not strictly proper")
            self.delay = smith["delay_samples"]
            self.yhat = [0.0] * self.delay  # ŷ[k−D] … ŷ[k−1], oldest first

    def step(self, r, y):
        """u[k] for r[k], y[k]."""
        e = r - y
        if self.model is not None:
            yhat = self.model.peek()
            yhat_d = self.yhat[0] if self.delay > 0 else yhat
            e = e - (yhat - yhat_d)
        v = self.c0.step(e)
        u = min(max(v, self.u_min), self.u_max)
        if self.model is not None:
            self.model.step(u)
            if self.delay > 0:
                self.yhat.append(yhat)
                del self.yhat[0]
        return u


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set-json", required=True, help="`hinf inspect BLOB --json`'s output")
    ap.add_argument("--run-id", default=os.environ.get("HINF_RUN_ID"), help="the run id")
    ap.add_argument("--iox2-config", default=os.environ.get("HINF_IOX2_CONFIG"),
                    help="the domain's iceoryx2.toml (plant-sim's ready event names it)")
    ap.add_argument("--csv", help="write k,t,r,y,u,status of every answered measurement here")
    a = ap.parse_args()
    if not a.run_id or not a.iox2_config:
        print("controller.py: give --run-id and --iox2-config", file=sys.stderr)
        return wire.EXIT_INVALID
    with open(a.set_json, encoding="utf-8") as f:
        s = json.load(f)
    try:
        law = Law(s)
    except ValueError as e:
        print(f"controller.py: {e}", file=sys.stderr)
        return wire.EXIT_INVALID
    ts = s["ts"]
    identity = int(s["plant_identity"], 16)

    run = wire.Run(a.iox2_config, a.run_id, f"controller-{a.run_id}")
    try:
        actuations = run.u.publisher_builder().create()
        hellos = run.hello.publisher_builder().create()
    except Exception as e:  # iceoryx2 raises its PublisherCreateError
        print(f"controller.py: run id {a.run_id} is taken: another controller serves it ({e})",
              file=sys.stderr)
        return wire.EXIT_RUN_TAKEN
    measurements = run.y.subscriber_builder().buffer_size(MEASUREMENT_QUEUE).create()
    y_ready = run.y_ready.listener_builder().create()
    u_ready = run.u_ready.notifier_builder().create()
    session = wire.fresh_nonce()
    hello = Hello(version=wire.PROTOCOL_VERSION, flags=wire.HELLO_EVENT_WAKE, session=session,
                  pid=os.getpid(), reserved=0, ts=ts, plant_identity=identity)

    # Handshake: announce until the first measurement of this session; it is also sample 0.
    give_up = time.monotonic() + HELLO_TIMEOUT_S
    m = None
    while m is None:
        hellos.send_copy(hello)
        wire.wait(y_ready, int(HELLO_INTERVAL_S * 1000))
        while (got := wire.take(measurements, Measurement)) is not None:
            if got.session == session:
                m = got
                break
        if m is None and time.monotonic() > give_up:
            print(f"controller.py: no plant answered within {HELLO_TIMEOUT_S} s", file=sys.stderr)
            return wire.EXIT_PEER_LOST
    if m.status & wire.REJECTED:
        name = wire.REFUSAL_NAMES.get(m.reason, "other")
        print(f"controller.py: the plant refused this controller ({name})", file=sys.stderr)
        return wire.EXIT_RUN_TAKEN if m.reason == wire.REFUSAL_RUN_TAKEN else wire.EXIT_INCOMPATIBLE
    if m.version != wire.PROTOCOL_VERSION or not wire.same_period(m.ts, ts):
        print(f"controller.py: incompatible plant (version {m.version}, ts {m.ts} s)",
              file=sys.stderr)
        return wire.EXIT_INCOMPATIBLE
    plant = m.plant

    out = open(a.csv, "w", encoding="utf-8") if a.csv else None
    if out:
        out.write(CSV_HEADER + "\n")
    while True:
        if m.status & wire.FINAL:
            break
        u = law.step(m.r, m.y)
        actuations.send_copy(Actuation(version=wire.PROTOCOL_VERSION, status=wire.CTL_EVENT_WAKE,
                                       reason=0, reserved=0, seq=m.seq, session=session,
                                       plant=plant, u=u))
        if m.status & wire.EVENT_WAKE:
            u_ready.notify()
        if out:
            out.write(f"{m.seq},{m.t!r},{m.r!r},{m.y!r},{u!r},{m.status}\n")
        until = time.monotonic() + PLANT_TIMEOUT_S
        nxt = None
        while nxt is None:
            got = wire.take(measurements, Measurement)
            if got is None:
                if time.monotonic() > until:
                    print(f"controller.py: plant lost after k = {m.seq}", file=sys.stderr)
                    return wire.EXIT_PEER_LOST
                wire.wait(y_ready, wire.MAX_EVENT_WAIT_MS)
                continue
            if got.session == session and got.plant == plant:
                nxt = got
            elif got.session == 0 and got.plant == plant and got.status & wire.CONTROLLER_LOST:
                print("controller.py: the plant declared this controller lost", file=sys.stderr)
                return wire.EXIT_PEER_LOST
        m = nxt
    if out:
        out.close()
    return wire.EXIT_DONE


if __name__ == "__main__":
    sys.exit(main())

/*
 * hinf_wire.h: the samples of the hinf loop over iceoryx2, for C and C++
 * clients (a plant or a controller of your own).
 *
 * The Rust definitions in hinf-wire/src/lib.rs are the source; the test
 * hinf-wire/tests/c_header.rs compiles this header and checks every size,
 * offset, constant and the plant identity against them. The protocol
 * (services, handshake, timing, refusals) is in docs/protocol.md.
 *
 * All fields are native-endian (little-endian on every supported target),
 * every struct has alignment 8 and no implicit padding.
 */
#ifndef HINF_WIRE_H
#define HINF_WIRE_H

#include <stddef.h>
#include <stdint.h>
#include <string.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The protocol version every message carries. */
#define HINF_PROTOCOL_VERSION 2u

/* The iceoryx2 payload type names (iceoryx2 matches payloads by these). */
#define HINF_MEASUREMENT_TYPE_NAME "hinf::wire::Measurement"
#define HINF_ACTUATION_TYPE_NAME "hinf::wire::Actuation"
#define HINF_HELLO_TYPE_NAME "hinf::wire::Hello"

/* Measurement.status bits (plant -> controller). */
#define HINF_PLANT_LOCKSTEP (1u << 0)
#define HINF_PLANT_EVENT_WAKE (1u << 1)
#define HINF_PLANT_RESUME (1u << 2)
#define HINF_PLANT_SAFE_ACTUATION (1u << 3)
#define HINF_PLANT_CONTROLLER_LOST (1u << 4)
#define HINF_PLANT_REJECTED (1u << 5)
#define HINF_PLANT_FINAL (1u << 6)
#define HINF_PLANT_LATE_ACTUATION (1u << 7)

/* Actuation.status bits (controller -> plant). */
#define HINF_CONTROLLER_SATURATED (1u << 0)
#define HINF_CONTROLLER_EVENT_WAKE (1u << 1)
#define HINF_CONTROLLER_GAP (1u << 2)
#define HINF_CONTROLLER_JOINED (1u << 3)
#define HINF_CONTROLLER_REFUSED (1u << 4)

/* Hello.flags bits. */
#define HINF_HELLO_EVENT_WAKE (1u << 0)

/* Refusal reason codes (Measurement.reason with REJECTED, Actuation.reason with REFUSED). */
#define HINF_REFUSAL_VERSION 1u
#define HINF_REFUSAL_PERIOD 2u
#define HINF_REFUSAL_IDENTITY 3u
#define HINF_REFUSAL_RUN_TAKEN 4u
#define HINF_REFUSAL_OTHER 255u

/* "No plant identity" (a law or a peer that carries none). */
#define HINF_NO_IDENTITY 0u

/* y[k] and r[k], plant -> controller, once a period. */
typedef struct hinf_measurement {
    uint32_t version;   /* HINF_PROTOCOL_VERSION */
    uint32_t status;    /* HINF_PLANT_* bits */
    uint32_t reason;    /* HINF_REFUSAL_* with HINF_PLANT_REJECTED, else 0 */
    uint32_t pid;       /* the plant's process id */
    uint64_t seq;       /* the sample index k */
    uint64_t session;   /* the controller's session (from its hello); 0: none */
    uint64_t plant;     /* this plant instance, drawn at start, never 0 */
    double t;           /* k * ts, s */
    double ts;          /* the sample period, s */
    double y;           /* the measured output y[k] */
    double r;           /* the reference r[k] */
    double u_applied;   /* the actuation applied over the previous period */
} hinf_measurement;

/* u[k], controller -> plant, the answer to the measurement with the same seq. */
typedef struct hinf_actuation {
    uint32_t version;   /* HINF_PROTOCOL_VERSION */
    uint32_t status;    /* HINF_CONTROLLER_* bits */
    uint32_t reason;    /* HINF_REFUSAL_* with HINF_CONTROLLER_REFUSED, else 0 */
    uint32_t reserved;  /* zero */
    uint64_t seq;       /* the k this answers */
    uint64_t session;   /* the sender's session */
    uint64_t plant;     /* the plant instance this answers (Measurement.plant) */
    double u;           /* the actuation u[k] */
} hinf_actuation;

/* A controller announcing itself (repeated until a measurement of its session arrives). */
typedef struct hinf_hello {
    uint32_t version;        /* HINF_PROTOCOL_VERSION */
    uint32_t flags;          /* HINF_HELLO_* bits */
    uint64_t session;        /* unique to this controller instance, never 0 */
    uint32_t pid;            /* the controller's process id */
    uint32_t reserved;       /* zero */
    double ts;               /* the controller's sample period, s */
    uint64_t plant_identity; /* the law's plant identity; HINF_NO_IDENTITY if unknown */
} hinf_hello;

#if defined(__cplusplus)
#define HINF_STATIC_ASSERT static_assert
#else
#define HINF_STATIC_ASSERT _Static_assert
#endif

HINF_STATIC_ASSERT(sizeof(hinf_measurement) == 80, "Measurement is 80 bytes");
HINF_STATIC_ASSERT(offsetof(hinf_measurement, seq) == 16, "Measurement.seq at 16");
HINF_STATIC_ASSERT(offsetof(hinf_measurement, t) == 40, "Measurement.t at 40");
HINF_STATIC_ASSERT(offsetof(hinf_measurement, u_applied) == 72, "Measurement.u_applied at 72");
HINF_STATIC_ASSERT(sizeof(hinf_actuation) == 48, "Actuation is 48 bytes");
HINF_STATIC_ASSERT(offsetof(hinf_actuation, seq) == 16, "Actuation.seq at 16");
HINF_STATIC_ASSERT(offsetof(hinf_actuation, u) == 40, "Actuation.u at 40");
HINF_STATIC_ASSERT(sizeof(hinf_hello) == 40, "Hello is 40 bytes");
HINF_STATIC_ASSERT(offsetof(hinf_hello, ts) == 24, "Hello.ts at 24");
HINF_STATIC_ASSERT(offsetof(hinf_hello, plant_identity) == 32, "Hello.plant_identity at 32");

/*
 * The plant identity of num(s)/den(s) (highest power first) sampled at ts s:
 * leading zeros removed, every coefficient divided by den's leading one
 * (-0.0 written as +0.0), then 64-bit FNV-1a over: u32 len(num), num as f64
 * bits, u32 len(den), den as f64 bits, ts as f64 bits, all little-endian; 0
 * becomes 1. Returns HINF_NO_IDENTITY for a malformed plant (no non-zero
 * denominator coefficient, an empty numerator, a non-finite value).
 */
static inline uint64_t hinf_fnv1a_(uint64_t h, const void *bytes, size_t n) {
    const unsigned char *p = (const unsigned char *)bytes;
    for (size_t i = 0; i < n; i++) {
        h ^= (uint64_t)p[i];
        h *= 0x00000100000001b3ull;
    }
    return h;
}

static inline uint64_t hinf_le64_(uint64_t h, uint64_t v) {
    unsigned char b[8];
    for (int i = 0; i < 8; i++) {
        b[i] = (unsigned char)(v >> (8 * i));
    }
    return hinf_fnv1a_(h, b, 8);
}

static inline uint64_t hinf_le32_(uint64_t h, uint32_t v) {
    unsigned char b[4];
    for (int i = 0; i < 4; i++) {
        b[i] = (unsigned char)(v >> (8 * i));
    }
    return hinf_fnv1a_(h, b, 4);
}

static inline uint64_t hinf_f64_bits_(double x) {
    uint64_t bits;
    x = x + 0.0; /* -0.0 -> +0.0 */
    memcpy(&bits, &x, sizeof bits);
    return bits;
}

static inline int hinf_finite_(double x) { return x == x && x - x == 0.0; }

static inline uint64_t hinf_poly_(uint64_t h, const double *c, size_t n, double a0) {
    h = hinf_le32_(h, (uint32_t)n);
    for (size_t i = 0; i < n; i++) {
        h = hinf_le64_(h, hinf_f64_bits_(c[i] / a0));
    }
    return h;
}

static inline uint64_t hinf_plant_identity(const double *num, size_t nnum, const double *den,
                                           size_t nden, double ts) {
    for (size_t i = 0; i < nnum; i++) {
        if (!hinf_finite_(num[i])) return HINF_NO_IDENTITY;
    }
    for (size_t i = 0; i < nden; i++) {
        if (!hinf_finite_(den[i])) return HINF_NO_IDENTITY;
    }
    if (!hinf_finite_(ts) || nnum == 0) return HINF_NO_IDENTITY;
    while (nden > 0 && den[0] == 0.0) {
        den++;
        nden--;
    }
    if (nden == 0) return HINF_NO_IDENTITY;
    while (nnum > 1 && num[0] == 0.0) {
        num++;
        nnum--;
    }
    uint64_t h = 0xcbf29ce484222325ull;
    h = hinf_poly_(h, num, nnum, den[0]);
    h = hinf_poly_(h, den, nden, den[0]);
    h = hinf_le64_(h, hinf_f64_bits_(ts));
    return h == HINF_NO_IDENTITY ? 1u : h;
}

#ifdef __cplusplus
}
#endif

#endif /* HINF_WIRE_H */

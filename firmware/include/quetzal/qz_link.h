/*
 * The ground link's state: MAVLink 2 framing, signing, the reply queue and
 * the telemetry schedule, held for the node (qz_node.h) in opaque storage.
 *
 * The MAVLink C library is generated at build time (tools/mavgen.py) and is
 * private to the core's sources (src/qz_link_priv.h), so this header, which
 * cffi reads as it is, names none of its types: QzLink is a block of words
 * large enough for the private state (checked at compile time). The port
 * never touches it; it only owns the QzNode that holds it.
 * What goes over the link is described in docs/link.md.
 */
#ifndef QZ_LINK_H
#define QZ_LINK_H

#include <stdint.h>
#include "qz_params.h"

/* On a byte stream, a frame that has stopped halfway is given up (and its bytes after the start
 * scanned again for frames) after this long with no new byte: far longer than the gaps inside one
 * frame on a radio or a USB serial adapter (whose latency timer holds bytes up to 16 ms), far
 * shorter than the link-loss failsafe. Datagrams need no such wait: a frame never spans two. */
#define QZ_LINK_FRAME_IDLE_US 50000u

/* 8-byte words of private link state (src/qz_link_priv.h asserts that it fits). */
#define QZ_LINK_STORAGE_WORDS 416

typedef struct {
    uint64_t storage[QZ_LINK_STORAGE_WORDS];
} QzLink;

/* Telemetry streams, the index into QzLinkSettings.rate_hz (parameters SR_*). */
typedef enum {
    QZ_STREAM_HEARTBEAT = 0,      /* HEARTBEAT */
    QZ_STREAM_SYS_STATUS = 1,     /* SYS_STATUS */
    QZ_STREAM_ATTITUDE = 2,       /* ATTITUDE (3-2-1 angles, body rates) */
    QZ_STREAM_ATTITUDE_QUATERNION = 3, /* ATTITUDE_QUATERNION */
    QZ_STREAM_SCALED_IMU = 4,     /* SCALED_IMU: calibrated rates (mrad/s), specific force (mG) */
    QZ_STREAM_RAW_IMU = 5,        /* RAW_IMU: the ADC counts */
    QZ_STREAM_SERVO_OUTPUT_RAW = 6, /* SERVO_OUTPUT_RAW: ESC pulses, us */
    QZ_STREAM_BATTERY_STATUS = 7, /* BATTERY_STATUS */
    QZ_STREAM_COUNT = 8
} QzTelemetryStream;

/* Link counters since qz_node_init (they wrap at 2^32). */
typedef struct {
    uint32_t rx_bytes;
    uint32_t rx_messages;         /* frames with a good checksum */
    uint32_t rx_crc_errors;       /* frames dropped for a bad checksum or a header that no message has */
    uint32_t rx_rejected_unsigned;/* state-changing messages without a signature while signing is on */
    uint32_t rx_bad_signature;    /* signed frames whose signature does not verify (dropped) */
    uint32_t rx_replayed;         /* signed frames with an old timestamp: replays (dropped) */
    uint32_t tx_messages;
    uint32_t tx_bytes;
    uint32_t tx_replies_dropped;  /* replies that found the reply queue full (more asked than sent) */
    uint32_t tx_notices_limited;  /* STATUSTEXT answers to received messages held back by the rate limit */
} QzLinkStats;

#endif

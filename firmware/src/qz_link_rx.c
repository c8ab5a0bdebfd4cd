/*
 * Frames in: MAVLink 2 (and 1) frames from qz_link_frame.c, then our own signature policy,
 * verified on the link's own signing and stream tables, which lets a forged signature and a
 * replayed timestamp be counted apart, and compares the signature in constant time (below).
 */
#include "qz_link_priv.h"

#include <string.h>

/* Every byte is compared whatever the first difference. An early exit (memcmp, as the MAVLink
 * library's mavlink_signature_check does) tells whoever can time the answer how many leading bytes
 * of a forged signature are right; libFuzzer, which traces memcmp's operands, forged one that way. */
static bool same_signature(const uint8_t *a, const uint8_t *b)
{
    uint8_t diff = 0;
    for (int i = 0; i < 6; i++) {
        diff |= (uint8_t)(a[i] ^ b[i]);
    }
    return diff == 0u;
}

/* MAVLink 2 signing (mavlink.io, "Message signing"): the first 48 bits of SHA-256 over the secret
 * key, the header, the payload, the CRC, the link id and the 48-bit timestamp. */
static bool signature_ok(const QzLinkState *l, const mavlink_message_t *msg)
{
    mavlink_sha256_ctx ctx;
    uint8_t expect[6];
    mavlink_sha256_init(&ctx);
    mavlink_sha256_update(&ctx, l->signing.secret_key, sizeof l->signing.secret_key);
    mavlink_sha256_update(&ctx, (const uint8_t *)&msg->magic, MAVLINK_NUM_HEADER_BYTES);
    mavlink_sha256_update(&ctx, (const uint8_t *)_MAV_PAYLOAD(msg), msg->len);
    mavlink_sha256_update(&ctx, msg->ck, 2);
    mavlink_sha256_update(&ctx, msg->signature, 7);
    mavlink_sha256_final_48(&ctx, expect);
    return same_signature(expect, msg->signature + 7);
}

typedef enum { STAMP_OK, STAMP_OLD, STAMP_BAD } Stamp;

static uint64_t stamp48(const uint8_t *b)
{
    uint64_t t = 0;
    for (int i = 5; i >= 0; i--) {
        t = t << 8 | b[i];
    }
    return t;
}

/* The table's stalest stream: the longest since it last verified. */
static unsigned stalest(const QzLinkState *l)
{
    unsigned oldest = 0;
    for (unsigned i = 1; i < l->streams.num_signing_streams; i++) {
        if (l->stream_seen_us[i] < l->stream_seen_us[oldest]) {
            oldest = i;
        }
    }
    return oldest;
}

/* The timestamp rules of the same spec, once the signature is right: a stream (system, component,
 * link id) is new only with a timestamp less than a minute older than ours, and each stream's
 * timestamps must rise; the newest seen becomes the floor of our own. Stricter than the spec in
 * one way: a new stream must also be newer than the floor (what was accepted before a restart,
 * and the last timestamp of every stream evicted), so a captured frame cannot be replayed as the
 * first of a "new" stream, within the minute, after a restart or an eviction. */
static Stamp timestamp_check(QzLinkState *l, const mavlink_message_t *msg)
{
    const uint8_t *sig = msg->signature;
    uint64_t t = stamp48(sig + 1);
    mavlink_signing_streams_t *ss = &l->streams;
    unsigned i = 0;
    while (i < ss->num_signing_streams && !(ss->stream[i].sysid == msg->sysid &&
                                            ss->stream[i].compid == msg->compid && ss->stream[i].link_id == sig[0])) {
        i++;
    }
    if (i == ss->num_signing_streams) {
        if (t + MAVLINK_SIGNING_TIMESTAMP_LIMIT * 100000ull < l->signing.timestamp || t <= l->stream_floor_10us) {
            return STAMP_OLD;
        }
        if (i >= MAVLINK_MAX_SIGNING_STREAMS) {
            /* A full table makes room by evicting its stalest stream, whose last timestamp joins the
             * floor so that none of its old frames can come back as a "new" stream. */
            i = stalest(l);
            uint64_t last = stamp48(ss->stream[i].timestamp_bytes);
            if (t <= last) {
                return STAMP_OLD;
            }
            l->stream_floor_10us = last > l->stream_floor_10us ? last : l->stream_floor_10us;
        } else {
            ss->num_signing_streams++;
        }
        ss->stream[i].sysid = msg->sysid;
        ss->stream[i].compid = msg->compid;
        ss->stream[i].link_id = sig[0];
    } else if (t <= stamp48(ss->stream[i].timestamp_bytes)) {
        return STAMP_OLD; /* a replay */
    }
    memcpy(ss->stream[i].timestamp_bytes, sig + 1, 6);
    l->stream_seen_us[i] = l->tick_us;
    if (t > l->signing.timestamp) {
        l->signing.timestamp = t;
    }
    if (t > l->newest_10us) {
        l->newest_10us = t;
    }
    return STAMP_OK;
}

/* A frame that carries a signature: verified, counted by failure kind. */
static bool verify(QzLinkState *l, const mavlink_message_t *msg)
{
    Stamp stamp = signature_ok(l, msg) ? timestamp_check(l, msg) : STAMP_BAD;
    if (stamp == STAMP_OK) {
        return true;
    }
    if (stamp == STAMP_OLD) {
        l->stats.rx_replayed++;
    } else {
        l->stats.rx_bad_signature++;
    }
    return false;
}

bool qz_link_next(QzLinkState *l, const uint8_t *rx, size_t len, size_t *pos, bool datagram, uint64_t time_us,
                  bool *authenticated)
{
    size_t start = *pos;
    for (;;) {
        if (*pos >= len && (datagram || l->framer.carry_len == 0u)) {
            return false; /* all read, nothing held: the usual end of a tick's bytes, without a call */
        }
        bool got = datagram ? qz_frame_datagram(rx, len, pos, &l->rx_msg, &l->stats.rx_crc_errors)
                            : qz_frame_stream(&l->framer, rx, len, pos, time_us, &l->rx_msg, &l->stats.rx_crc_errors);
        l->stats.rx_bytes += (uint32_t)(*pos - start);
        start = *pos;
        if (!got) {
            return false;
        }
        l->stats.rx_messages++;
        bool is_signed = (l->rx_msg.incompat_flags & MAVLINK_IFLAG_SIGNED) != 0;
        if (!l->signing_on) {
            /* Without a key nothing can be checked; MAVLink lets such a system accept it. */
            *authenticated = true;
            return true;
        }
        if (is_signed) {
            if (!verify(l, &l->rx_msg)) {
                continue;
            }
            *authenticated = true;
            return true;
        }
        /* Unsigned while signing is on: handed on for the node to accept only what changes no state. */
        *authenticated = false;
        return true;
    }
}

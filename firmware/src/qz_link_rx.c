/*
 * Frames in: MAVLink 2 (and 1) framing with the library's re-entrant parser (header and payload
 * bytes taken in one pass each, below), then our own signature policy. The parser runs without signing state, so it
 * only frames and checks the CRC; signatures are verified here, on the link's own signing and
 * stream tables, which lets a forged signature and a replayed timestamp be counted apart, and
 * compares the signature in constant time (below).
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

typedef enum { STAMP_OK, STAMP_OLD, STAMP_NO_ROOM } Stamp;

/* The timestamp rules of the same spec, once the signature is right: a stream (system, component,
 * link id) is new only with a timestamp less than a minute older than ours, and each stream's
 * timestamps must rise; the newest seen becomes the floor of our own. */
static Stamp timestamp_check(QzLinkState *l, const mavlink_message_t *msg)
{
    const uint8_t *sig = msg->signature;
    uint64_t t = 0;
    for (int i = 5; i >= 0; i--) {
        t = t << 8 | sig[1 + i];
    }
    mavlink_signing_streams_t *ss = &l->streams;
    unsigned i = 0;
    while (i < ss->num_signing_streams && !(ss->stream[i].sysid == msg->sysid &&
                                            ss->stream[i].compid == msg->compid && ss->stream[i].link_id == sig[0])) {
        i++;
    }
    if (i == ss->num_signing_streams) {
        if (i >= MAVLINK_MAX_SIGNING_STREAMS) {
            return STAMP_NO_ROOM;
        }
        if (t + MAVLINK_SIGNING_TIMESTAMP_LIMIT * 100000ull < l->signing.timestamp) {
            return STAMP_OLD;
        }
        ss->stream[i].sysid = msg->sysid;
        ss->stream[i].compid = msg->compid;
        ss->stream[i].link_id = sig[0];
        ss->num_signing_streams++;
    } else {
        uint64_t last = 0;
        for (int k = 5; k >= 0; k--) {
            last = last << 8 | ss->stream[i].timestamp_bytes[k];
        }
        if (t <= last) {
            return STAMP_OLD; /* a replay */
        }
    }
    memcpy(ss->stream[i].timestamp_bytes, sig + 1, 6);
    if (t > l->signing.timestamp) {
        l->signing.timestamp = t;
    }
    return STAMP_OK;
}

/* A frame that carries a signature: verified, counted by failure kind. */
static bool verify(QzLinkState *l, const mavlink_message_t *msg)
{
    Stamp stamp = signature_ok(l, msg) ? timestamp_check(l, msg) : STAMP_NO_ROOM;
    if (stamp == STAMP_OK) {
        return true;
    }
    if (stamp == STAMP_OLD) {
        l->stats.rx_replayed++;
    } else {
        l->stats.rx_bad_signature++; /* a wrong signature, or no room for another signing stream */
    }
    return false;
}

/* take_header and take_payload stand in for the parser's states where it only stores and checksums
 * bytes; the parser's length check against MAVLINK_MAX_PAYLOAD_LEN is compiled out at 255. */
_Static_assert(MAVLINK_MAX_PAYLOAD_LEN >= 255, "the parser would check the length byte: take_header does not");

/*
 * A whole MAVLink 2 header (STX and the nine bytes after it) when rx holds it and the parser is
 * between frames: what the parser's header states do to those bytes, in one pass. Anything else
 * (MAVLink 1, a header split across ticks, an incompatibility flag we do not know) is left to the
 * parser, byte by byte.
 */
static bool take_header(QzLinkState *l, const uint8_t *h, size_t n)
{
    mavlink_status_t *st = &l->rx_status;
    if (n < MAVLINK_CORE_HEADER_LEN + 1u || h[0] != MAVLINK_STX || (h[2] & ~MAVLINK_IFLAG_MASK) != 0 ||
        (st->parse_state != MAVLINK_PARSE_STATE_IDLE && st->parse_state != MAVLINK_PARSE_STATE_UNINIT)) {
        return false;
    }
    mavlink_message_t *m = &l->rx_msg;
    m->magic = MAVLINK_STX;
    m->len = h[1];
    m->incompat_flags = h[2];
    m->compat_flags = h[3];
    m->seq = h[4];
    m->sysid = h[5];
    m->compid = h[6];
    m->msgid = (uint32_t)h[7] | (uint32_t)h[8] << 8 | (uint32_t)h[9] << 16;
    uint16_t crc = X25_INIT_CRC;
    for (size_t i = 1; i <= MAVLINK_CORE_HEADER_LEN; i++) {
        crc_accumulate(h[i], &crc);
    }
    m->checksum = crc;
    st->flags = (uint8_t)(st->flags & ~MAVLINK_STATUS_FLAG_IN_MAVLINK1);
    st->packet_idx = 0;
    st->parse_state = m->len > 0u ? MAVLINK_PARSE_STATE_GOT_MSGID3 : MAVLINK_PARSE_STATE_GOT_PAYLOAD;
    st->msg_received = MAVLINK_FRAMING_INCOMPLETE;
    return true;
}

/*
 * The payload bytes of the frame being parsed, as many as rx holds, in one pass: what the parser
 * does to each of them (store, checksum, and at the last one move to GOT_PAYLOAD), without its
 * per-byte dispatch, which costs several times the checksum. The checksum bytes (which end the
 * frame: zero fill, CRC extra, the message table) and the signature go through the parser.
 */
static size_t take_payload(QzLinkState *l, const uint8_t *rx, size_t n)
{
    mavlink_status_t *st = &l->rx_status;
    size_t k = (size_t)(l->rx_msg.len - st->packet_idx);
    k = k < n ? k : n;
    uint8_t *payload = (uint8_t *)_MAV_PAYLOAD_NON_CONST(&l->rx_msg) + st->packet_idx;
    uint16_t crc = l->rx_msg.checksum;
    for (size_t i = 0; i < k; i++) {
        payload[i] = rx[i];
        crc_accumulate(rx[i], &crc);
    }
    l->rx_msg.checksum = crc;
    st->packet_idx = (uint8_t)(st->packet_idx + k);
    if (st->packet_idx == l->rx_msg.len) {
        st->parse_state = MAVLINK_PARSE_STATE_GOT_PAYLOAD;
    }
    st->msg_received = MAVLINK_FRAMING_INCOMPLETE;
    return k;
}

bool qz_link_next(QzLinkState *l, const uint8_t *rx, size_t len, size_t *pos, bool *authenticated)
{
    while (*pos < len) {
        if (l->rx_status.parse_state == MAVLINK_PARSE_STATE_GOT_MSGID3 &&
            l->rx_status.packet_idx < l->rx_msg.len) {
            size_t k = take_payload(l, rx + *pos, len - *pos);
            *pos += k;
            l->stats.rx_bytes += (uint32_t)k;
            continue;
        }
        if (take_header(l, rx + *pos, len - *pos)) {
            *pos += MAVLINK_CORE_HEADER_LEN + 1u;
            l->stats.rx_bytes += MAVLINK_CORE_HEADER_LEN + 1u;
            continue;
        }
        uint8_t c = rx[(*pos)++];
        l->stats.rx_bytes++;
        /* Parsed in place, with no copy out: the frame is handled before the next call. */
        uint8_t r = mavlink_frame_char_buffer(&l->rx_msg, &l->rx_status, c, NULL, NULL);
        if (r == MAVLINK_FRAMING_INCOMPLETE) {
            continue;
        }
        if (r != MAVLINK_FRAMING_OK) {
            l->stats.rx_crc_errors++;
            continue;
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
    return false;
}

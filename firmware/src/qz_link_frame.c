/*
 * MAVLink framing that one bad frame cannot desynchronise (qz_link_priv.h: qz_frame_*).
 *
 * A MAVLink parser that trusts a frame's length byte can be blinded by two bytes: STX and a length
 * of 255 make it swallow the next 255 bytes, a KILL among them, as payload. Here a frame is only
 * what passes every check — a start byte, a header that names a known message with a length it
 * allows and no unknown incompatibility flag, and the CRC with the message's CRC extra — and
 * whenever a candidate fails, it is abandoned and the bytes after its start byte are scanned
 * again, so a real frame inside the garbage is still found. The result over any byte sequence is
 * the greedy one: from left to right, at each start byte, take the frame there if it is complete
 * and valid, else move one byte on.
 *
 * When the frame is complete is a property of the transport:
 *   - a datagram (UDP) is one segment: a frame never spans datagrams, so whatever is incomplete at
 *     its end is garbage, and one sender's garbage cannot reach into the next datagram;
 *   - a byte stream (serial, TCP) keeps an incomplete candidate between ticks, in a carry buffer
 *     as long as the longest frame; after QZ_LINK_FRAME_IDLE_US with no byte, the candidate is treated
 *     as garbage (a line that has gone quiet is not in the middle of a frame), so a frame start
 *     claiming 255 bytes before a KILL delays the KILL by at most that long (or until the claimed
 *     bytes have arrived and failed their CRC, whichever comes first).
 */
#include "qz_link_priv.h"

#include <string.h>

enum {
    V2_HEADER = MAVLINK_CORE_HEADER_LEN + 1u, /* STX and nine bytes */
    V1_HEADER = MAVLINK_CORE_HEADER_MAVLINK1_LEN + 1u,
    CHECKSUM = MAVLINK_NUM_CHECKSUM_BYTES
};
_Static_assert(MAVLINK_MAX_PACKET_LEN <= sizeof(((QzFramer *)0)->carry),
               "the carry must hold the longest frame, or a stream's candidate could never complete");

typedef enum { HEADER_BAD, HEADER_SHORT, HEADER_OK } Header;

/* The header at b[0] (n >= 1 bytes there, b[0] a start byte): its total frame length and message
 * entry when it is whole and valid. Bytes that already prove it invalid make it bad at once. */
static Header header(const uint8_t *b, size_t n, size_t *frame_len, const mavlink_msg_entry_t **entry)
{
    const bool v2 = b[0] == MAVLINK_STX;
    if (v2 && n >= 3u && (b[2] & ~MAVLINK_IFLAG_SIGNED) != 0u) {
        return HEADER_BAD; /* an incompatibility flag we do not know: the frame cannot be read */
    }
    const size_t head = v2 ? V2_HEADER : V1_HEADER;
    if (n < head) {
        return HEADER_SHORT;
    }
    uint32_t msgid = v2 ? (uint32_t)b[7] | (uint32_t)b[8] << 8 | (uint32_t)b[9] << 16 : b[5];
    const mavlink_msg_entry_t *e = mavlink_get_msg_entry(msgid);
    /* MAVLink 2 trims trailing zero bytes off the payload; MAVLink 1 has no extensions to leave out. */
    if (e == NULL || b[1] > e->max_msg_len || (!v2 && b[1] < e->min_msg_len)) {
        return HEADER_BAD;
    }
    *entry = e;
    *frame_len = head + b[1] + CHECKSUM + (v2 && (b[2] & MAVLINK_IFLAG_SIGNED) ? MAVLINK_SIGNATURE_BLOCK_LEN : 0u);
    return HEADER_OK;
}

/* The whole frame f[0..frame_len), CRC included: checked and unpacked into msg, true when good.
 * The payload is copied while it is checksummed, one pass over it (msg is scratch until true). */
static bool unpack(const uint8_t *f, const mavlink_msg_entry_t *e, mavlink_message_t *msg)
{
    const bool v2 = f[0] == MAVLINK_STX;
    const size_t head = v2 ? V2_HEADER : V1_HEADER;
    const uint8_t len = f[1];
    uint16_t crc = X25_INIT_CRC;
    for (size_t i = 1; i < head; i++) {
        crc_accumulate(f[i], &crc);
    }
    uint8_t *payload = (uint8_t *)_MAV_PAYLOAD_NON_CONST(msg);
    const uint8_t *src = f + head;
    for (size_t i = 0; i < len; i++) {
        payload[i] = src[i];
        crc_accumulate(src[i], &crc);
    }
    crc_accumulate(e->crc_extra, &crc);
    const uint8_t *ck = src + len;
    if (ck[0] != (uint8_t)(crc & 0xFFu) || ck[1] != (uint8_t)(crc >> 8)) {
        return false;
    }
    msg->magic = f[0];
    msg->len = len;
    if (v2) {
        msg->incompat_flags = f[2];
        msg->compat_flags = f[3];
        msg->seq = f[4];
        msg->sysid = f[5];
        msg->compid = f[6];
        msg->msgid = (uint32_t)f[7] | (uint32_t)f[8] << 8 | (uint32_t)f[9] << 16;
    } else {
        msg->incompat_flags = 0u;
        msg->compat_flags = 0u;
        msg->seq = f[2];
        msg->sysid = f[3];
        msg->compid = f[4];
        msg->msgid = f[5];
    }
    if (len < e->max_msg_len) { /* a trimmed payload decodes as if its zeros had been sent */
        memset(payload + len, 0, (size_t)(e->max_msg_len - len));
    }
    msg->checksum = crc;
    msg->ck[0] = ck[0];
    msg->ck[1] = ck[1];
    if (msg->incompat_flags & MAVLINK_IFLAG_SIGNED) {
        memcpy(msg->signature, ck + CHECKSUM, MAVLINK_SIGNATURE_BLOCK_LEN);
    }
    return true;
}

typedef enum { SCAN_FRAME, SCAN_PARTIAL, SCAN_END } Scan;

/*
 * The next frame in b[*pos..n): SCAN_FRAME with *pos after it; SCAN_PARTIAL with *pos at the first
 * candidate that more bytes could complete (never when final); SCAN_END with *pos at n when nothing
 * is left that could be a frame. Complete candidates that fail their CRC count in *crc_errors.
 */
static Scan scan(const uint8_t *b, size_t n, size_t *pos, bool final, mavlink_message_t *msg,
                 uint32_t *crc_errors)
{
    size_t i = *pos;
    while (i < n) {
        if (b[i] != MAVLINK_STX && b[i] != MAVLINK_STX_MAVLINK1) {
            i++;
            continue;
        }
        size_t frame_len = 0;
        const mavlink_msg_entry_t *e = NULL;
        Header h = header(b + i, n - i, &frame_len, &e);
        if (h == HEADER_OK && frame_len <= n - i) {
            if (unpack(b + i, e, msg)) {
                *pos = i + frame_len;
                return SCAN_FRAME;
            }
            (*crc_errors)++;
        } else if (h != HEADER_BAD && !final) {
            *pos = i;
            return SCAN_PARTIAL;
        } else if (h == HEADER_BAD) {
            (*crc_errors)++;
        }
        i++; /* abandoned: the bytes after its start byte are scanned again */
    }
    *pos = n;
    return SCAN_END;
}

void qz_frame_reset(QzFramer *f)
{
    f->carry_len = 0;
    f->last_byte_us = 0;
}

bool qz_frame_datagram(const uint8_t *d, size_t n, size_t *pos, mavlink_message_t *msg, uint32_t *crc_errors)
{
    return scan(d, n, pos, true, msg, crc_errors) == SCAN_FRAME;
}

bool qz_frame_stream(QzFramer *f, const uint8_t *rx, size_t n, size_t *pos, uint64_t time_us,
                     mavlink_message_t *msg, uint32_t *crc_errors)
{
    if (*pos < n) {
        f->last_byte_us = time_us;
    }
    for (;;) {
        if (f->carry_len == 0u) {
            /* The common case, whole frames in this tick's bytes: read in place, no copy. */
            size_t p = *pos;
            Scan s = scan(rx, n, &p, false, msg, crc_errors);
            if (s == SCAN_PARTIAL) {
                f->carry_len = (uint16_t)(n - p); /* shorter than a frame, or it would be complete */
                memcpy(f->carry, rx + p, f->carry_len);
                p = n;
            }
            *pos = p;
            return s == SCAN_FRAME;
        }
        size_t k = sizeof f->carry - f->carry_len;
        k = k < n - *pos ? k : n - *pos;
        if (k > 0u) { /* rx may be NULL on a tick without bytes */
            memcpy(f->carry + f->carry_len, rx + *pos, k);
            f->carry_len = (uint16_t)(f->carry_len + k);
            *pos += k;
        }
        /* Quiet for long enough with nothing new: what is held cannot be the start of a frame. */
        bool final = *pos == n && n == 0u && time_us - f->last_byte_us >= QZ_LINK_FRAME_IDLE_US;
        size_t p = 0;
        Scan s = scan(f->carry, f->carry_len, &p, final, msg, crc_errors);
        if (s == SCAN_PARTIAL && p == 0u && *pos < n) {
            p = 1; /* unreachable (a full carry holds any frame whole); never loop on it */
        }
        f->carry_len = (uint16_t)(f->carry_len - p);
        memmove(f->carry, f->carry + p, f->carry_len);
        if (s == SCAN_FRAME) {
            return true;
        }
        if (*pos == n && f->carry_len > 0u) {
            return false; /* a partial candidate waits for more bytes */
        }
    }
}

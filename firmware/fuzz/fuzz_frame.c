/*
 * libFuzzer target: the framing property (qz_link_frame.c), not only "no crash".
 *
 * Input: one mode byte (bit 0: datagrams, else a byte stream), then chunks of [length byte][that
 * many bytes], one chunk per 100 ms tick: a datagram each, or the stream's bytes of that tick (a
 * chunk of length 0 is a quiet tick, which on a stream ends a held frame). A known frame F is
 * appended right after the last chunk's bytes, in the same datagram or tick, and a quiet tick
 * follows.
 *
 * Checked, aborting on any difference:
 *   1. The frames the framer returns are exactly those of a reference written here from the
 *      MAVLink specification, in the same order: per segment (a datagram; on a stream, the bytes
 *      between quiet ticks), from left to right, at each start byte take the frame there if its
 *      header names a known message with a length it allows, no unknown incompatibility flag, it
 *      lies wholly in the segment and its CRC (with the message's CRC extra) is right; else move
 *      one byte on.
 *   2. F, placed after whatever garbage the fuzzer chose, is found, unless a reference frame
 *      covers its first byte (then it is part of that frame, in the reference as in the framer).
 * Plus ASan and UBSan, as for every target.
 */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "qz_link_priv.h"

enum { MAX_FRAMES = 4096, TICK_US = 100000 };

typedef struct {
    uint32_t msgid;
    uint8_t seq, sysid, compid, len;
    uint16_t checksum;
    uint8_t payload[255];
} Seen;

static Seen got[MAX_FRAMES], want[MAX_FRAMES];
static size_t n_got, n_want;
static size_t f_covered; /* 1 when a reference frame covered F's first byte */

static void require(int ok)
{
    if (!ok) {
        abort();
    }
}

static void note(Seen *list, size_t *n, const mavlink_message_t *m)
{
    require(*n < MAX_FRAMES);
    Seen *s = &list[(*n)++];
    memset(s, 0, sizeof *s);
    s->msgid = m->msgid;
    s->seq = m->seq;
    s->sysid = m->sysid;
    s->compid = m->compid;
    s->len = m->len;
    s->checksum = m->checksum;
    memcpy(s->payload, _MAV_PAYLOAD(m), m->len);
}

/* The reference: the length of the valid frame at b[0] within n bytes, 0 if there is none. */
static size_t reference_frame(const uint8_t *b, size_t n)
{
    size_t head, len, total;
    uint32_t msgid;
    if (b[0] == 0xFD) {
        if (n < 10 || (b[2] & ~0x01) != 0) {
            return 0;
        }
        head = 10;
        msgid = (uint32_t)b[7] | (uint32_t)b[8] << 8 | (uint32_t)b[9] << 16;
    } else if (b[0] == 0xFE) {
        if (n < 6) {
            return 0;
        }
        head = 6;
        msgid = b[5];
    } else {
        return 0;
    }
    len = b[1];
    const mavlink_msg_entry_t *e = mavlink_get_msg_entry(msgid);
    if (e == NULL || len > e->max_msg_len || (b[0] == 0xFE && len < e->min_msg_len)) {
        return 0;
    }
    total = head + len + 2 + (b[0] == 0xFD && (b[2] & 0x01) ? 13 : 0);
    if (total > n) {
        return 0;
    }
    uint16_t crc = crc_calculate(b + 1, (uint16_t)(head - 1 + len));
    crc_accumulate(e->crc_extra, &crc);
    return (b[head + len] == (crc & 0xFF) && b[head + len + 1] == (crc >> 8)) ? total : 0;
}

static void reference_frames(const uint8_t *seg, size_t n, size_t f_at)
{
    size_t i = 0;
    while (i < n) {
        size_t k = reference_frame(seg + i, n - i);
        if (k == 0) {
            i++;
            continue;
        }
        if (f_at != SIZE_MAX && i < f_at && i + k > f_at) {
            f_covered = 1;
        }
        mavlink_message_t m;
        memset(&m, 0, sizeof m);
        m.msgid = seg[0 + i] == 0xFD ? (uint32_t)seg[i + 7] | (uint32_t)seg[i + 8] << 8 | (uint32_t)seg[i + 9] << 16
                                     : seg[i + 5];
        size_t head = seg[i] == 0xFD ? 10 : 6;
        m.seq = seg[i + (seg[i] == 0xFD ? 4 : 2)];
        m.sysid = seg[i + (seg[i] == 0xFD ? 5 : 3)];
        m.compid = seg[i + (seg[i] == 0xFD ? 6 : 4)];
        m.len = seg[i + 1];
        m.checksum = (uint16_t)(seg[i + head + m.len] | seg[i + head + m.len + 1] << 8);
        memcpy(_MAV_PAYLOAD_NON_CONST(&m), seg + i + head, m.len);
        note(want, &n_want, &m);
        i += k;
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static uint8_t f[MAVLINK_MAX_PACKET_LEN];
    static size_t f_len;
    static uint8_t segment[1 << 17]; /* the reference's view: the current segment's bytes */
    static uint8_t tick_bytes[256 + MAVLINK_MAX_PACKET_LEN];
    static QzFramer framer;
    static mavlink_message_t msg;
    if (f_len == 0) {
        mavlink_status_t st;
        memset(&st, 0, sizeof st);
        mavlink_message_t m;
        mavlink_msg_command_long_pack_status(255, 190, &st, &m, 1, 1, MAV_CMD_COMPONENT_ARM_DISARM, 0, 0,
                                             21196.0f, 0, 0, 0, 0, 0);
        f_len = mavlink_msg_to_send_buffer(f, &m);
    }
    if (size < 1) {
        return 0;
    }
    const bool datagrams = (data[0] & 1u) != 0;
    n_got = n_want = 0;
    f_covered = 0;
    qz_frame_reset(&framer);
    size_t seg_len = 0, f_at = SIZE_MAX;
    uint32_t crc_errors = 0;
    uint64_t t = TICK_US;
    size_t pos = 1;
    bool last = false, quiet_done = false;
    while (!quiet_done) {
        size_t n = 0;
        if (!last) {
            if (pos < size) {
                n = data[pos++];
                n = n < size - pos ? n : size - pos;
                memcpy(tick_bytes, data + pos, n);
                pos += n;
            }
            if (pos >= size) { /* the last chunk: F right after its bytes */
                memcpy(tick_bytes + n, f, f_len);
                f_at = seg_len + n;
                n += f_len;
                last = true;
            }
        } else {
            quiet_done = true; /* the quiet tick after F */
        }
        /* The framer, as the node calls it. */
        size_t p = 0;
        if (datagrams) {
            while (qz_frame_datagram(tick_bytes, n, &p, &msg, &crc_errors)) {
                note(got, &n_got, &msg);
            }
        } else {
            while (qz_frame_stream(&framer, n > 0 ? tick_bytes : NULL, n, &p, t, &msg, &crc_errors)) {
                note(got, &n_got, &msg);
            }
        }
        /* The reference, by segments: a datagram, or the stream up to a quiet tick. */
        require(seg_len + n <= sizeof segment);
        memcpy(segment + seg_len, tick_bytes, n);
        seg_len += n;
        if (datagrams || n == 0) {
            reference_frames(segment, seg_len, f_at);
            seg_len = 0;
            f_at = SIZE_MAX;
        }
        t += TICK_US;
    }
    require(n_got == n_want);
    for (size_t i = 0; i < n_got; i++) {
        require(memcmp(&got[i], &want[i], sizeof got[i]) == 0);
    }
    /* F is found (the last frame of both lists) unless a frame of the garbage covered its start. */
    if (!f_covered) {
        require(n_got > 0 && got[n_got - 1].msgid == MAVLINK_MSG_ID_COMMAND_LONG &&
                got[n_got - 1].len == f[1] && memcmp(got[n_got - 1].payload, f + 10, f[1]) == 0);
    }
    return 0;
}

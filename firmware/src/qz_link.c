/* The link's state: signing, frames out, the reply and text queues, text building (qz_link_priv.h). */
#include "qz_link_priv.h"

#include <math.h>
#include <string.h>

/* qz_crc_table[i]: byte i through eight steps of the reflected CRC-16 polynomial 0x8408
 * (c = c & 1 ? (c >> 1) ^ 0x8408 : c >> 1), so crc' = (crc >> 8) ^ table[(crc ^ byte) & 0xFF]
 * equals the library's bitwise crc_accumulate for every crc and byte. */
const uint16_t qz_crc_table[256] = {
    0x0000, 0x1189, 0x2312, 0x329B, 0x4624, 0x57AD, 0x6536, 0x74BF,
    0x8C48, 0x9DC1, 0xAF5A, 0xBED3, 0xCA6C, 0xDBE5, 0xE97E, 0xF8F7,
    0x1081, 0x0108, 0x3393, 0x221A, 0x56A5, 0x472C, 0x75B7, 0x643E,
    0x9CC9, 0x8D40, 0xBFDB, 0xAE52, 0xDAED, 0xCB64, 0xF9FF, 0xE876,
    0x2102, 0x308B, 0x0210, 0x1399, 0x6726, 0x76AF, 0x4434, 0x55BD,
    0xAD4A, 0xBCC3, 0x8E58, 0x9FD1, 0xEB6E, 0xFAE7, 0xC87C, 0xD9F5,
    0x3183, 0x200A, 0x1291, 0x0318, 0x77A7, 0x662E, 0x54B5, 0x453C,
    0xBDCB, 0xAC42, 0x9ED9, 0x8F50, 0xFBEF, 0xEA66, 0xD8FD, 0xC974,
    0x4204, 0x538D, 0x6116, 0x709F, 0x0420, 0x15A9, 0x2732, 0x36BB,
    0xCE4C, 0xDFC5, 0xED5E, 0xFCD7, 0x8868, 0x99E1, 0xAB7A, 0xBAF3,
    0x5285, 0x430C, 0x7197, 0x601E, 0x14A1, 0x0528, 0x37B3, 0x263A,
    0xDECD, 0xCF44, 0xFDDF, 0xEC56, 0x98E9, 0x8960, 0xBBFB, 0xAA72,
    0x6306, 0x728F, 0x4014, 0x519D, 0x2522, 0x34AB, 0x0630, 0x17B9,
    0xEF4E, 0xFEC7, 0xCC5C, 0xDDD5, 0xA96A, 0xB8E3, 0x8A78, 0x9BF1,
    0x7387, 0x620E, 0x5095, 0x411C, 0x35A3, 0x242A, 0x16B1, 0x0738,
    0xFFCF, 0xEE46, 0xDCDD, 0xCD54, 0xB9EB, 0xA862, 0x9AF9, 0x8B70,
    0x8408, 0x9581, 0xA71A, 0xB693, 0xC22C, 0xD3A5, 0xE13E, 0xF0B7,
    0x0840, 0x19C9, 0x2B52, 0x3ADB, 0x4E64, 0x5FED, 0x6D76, 0x7CFF,
    0x9489, 0x8500, 0xB79B, 0xA612, 0xD2AD, 0xC324, 0xF1BF, 0xE036,
    0x18C1, 0x0948, 0x3BD3, 0x2A5A, 0x5EE5, 0x4F6C, 0x7DF7, 0x6C7E,
    0xA50A, 0xB483, 0x8618, 0x9791, 0xE32E, 0xF2A7, 0xC03C, 0xD1B5,
    0x2942, 0x38CB, 0x0A50, 0x1BD9, 0x6F66, 0x7EEF, 0x4C74, 0x5DFD,
    0xB58B, 0xA402, 0x9699, 0x8710, 0xF3AF, 0xE226, 0xD0BD, 0xC134,
    0x39C3, 0x284A, 0x1AD1, 0x0B58, 0x7FE7, 0x6E6E, 0x5CF5, 0x4D7C,
    0xC60C, 0xD785, 0xE51E, 0xF497, 0x8028, 0x91A1, 0xA33A, 0xB2B3,
    0x4A44, 0x5BCD, 0x6956, 0x78DF, 0x0C60, 0x1DE9, 0x2F72, 0x3EFB,
    0xD68D, 0xC704, 0xF59F, 0xE416, 0x90A9, 0x8120, 0xB3BB, 0xA232,
    0x5AC5, 0x4B4C, 0x79D7, 0x685E, 0x1CE1, 0x0D68, 0x3FF3, 0x2E7A,
    0xE70E, 0xF687, 0xC41C, 0xD595, 0xA12A, 0xB0A3, 0x8238, 0x93B1,
    0x6B46, 0x7ACF, 0x4854, 0x59DD, 0x2D62, 0x3CEB, 0x0E70, 0x1FF9,
    0xF78F, 0xE606, 0xD49D, 0xC514, 0xB1AB, 0xA022, 0x92B9, 0x8330,
    0x7BC7, 0x6A4E, 0x58D5, 0x495C, 0x3DE3, 0x2C6A, 0x1EF1, 0x0F78,
};

void qz_link_init(QzLinkState *l, uint8_t system_id)
{
    memset(l, 0, sizeof *l);
    qz_frame_reset(&l->framer);
    l->system_id = system_id;
    l->param_list_next = -1;
}

bool qz_link_set_key(QzLinkState *l, const uint8_t *key32, uint64_t now_10us, uint64_t floor_10us)
{
    if (key32 != NULL) {
        uint8_t differ = 0;
        for (size_t i = 1; i < 32u; i++) {
            differ |= (uint8_t)(key32[i] ^ key32[0]);
        }
        if (differ == 0u) {
            return false;
        }
    }
    memset(&l->signing, 0, sizeof l->signing);
    memset(&l->streams, 0, sizeof l->streams);
    l->signing_on = key32 != NULL;
    l->sign_clock_set = false;
    /* Our own clock never starts behind what was already accepted: outgoing timestamps too must be
     * newer than any the receivers have seen. */
    l->sign_base_10us = now_10us > floor_10us ? now_10us : floor_10us;
    l->stream_floor_10us = floor_10us;
    l->newest_10us = floor_10us;
    if (key32 != NULL) {
        memcpy(l->signing.secret_key, key32, sizeof l->signing.secret_key);
        l->signing.flags = MAVLINK_SIGNING_FLAG_SIGN_OUTGOING;
        l->signing.link_id = 0;
        l->signing.timestamp = l->sign_base_10us;
    }
    l->tx_status.signing = l->signing_on ? &l->signing : NULL;
    return true;
}

void qz_link_begin_tick(QzLinkState *l, uint64_t time_us)
{
    l->tx_status.signing = l->signing_on ? &l->signing : NULL;
    l->tx_status.signing_streams = NULL;
    l->tick_us = time_us;
    if (!l->signing_on) {
        return;
    }
    if (!l->sign_clock_set) {
        l->sign_base_us = time_us;
        l->sign_clock_set = true;
    }
    /* Never backwards: outgoing timestamps must keep increasing for the receivers' replay checks. */
    uint64_t now = time_us >= l->sign_base_us ? l->sign_base_10us + (time_us - l->sign_base_us) / 10u
                                              : l->sign_base_10us;
    if (now > l->signing.timestamp) {
        l->signing.timestamp = now;
    }
}

bool qz_link_room(const QzLinkState *l, const QzTx *tx, size_t max_payload)
{
    size_t frame = max_payload + MAVLINK_NUM_NON_PAYLOAD_BYTES + (l->signing_on ? MAVLINK_SIGNATURE_BLOCK_LEN : 0u);
    return tx->len + frame <= tx->cap;
}

void qz_link_emit(QzLinkState *l, QzTx *tx)
{
    uint16_t n = mavlink_msg_to_send_buffer(tx->buf + tx->len, &l->tx_msg);
    tx->len += n;
    l->stats.tx_messages++;
    l->stats.tx_bytes += n;
}

bool qz_link_reply(QzLinkState *l, const QzReply *reply)
{
    if (l->reply_count >= QZ_REPLY_QUEUE) {
        l->stats.tx_replies_dropped++;
        return false;
    }
    l->reply[(l->reply_head + l->reply_count) % QZ_REPLY_QUEUE] = *reply;
    l->reply_count++;
    return true;
}

static bool push(QzTextQueue *q, size_t cap, uint8_t severity, const char *text)
{
    if (q->count >= cap) {
        return false;
    }
    QzTextReply *t = &q->item[(q->head + q->count) % QZ_TEXT_QUEUE];
    t->severity = severity;
    memset(t->text, 0, sizeof t->text);
    for (size_t i = 0; i < sizeof t->text && text[i] != '\0'; i++) {
        t->text[i] = text[i];
    }
    q->count++;
    return true;
}

bool qz_link_text(QzLinkState *l, uint8_t severity, const char *text)
{
    if (!push(&l->texts, QZ_TEXT_QUEUE, severity, text)) {
        l->stats.tx_replies_dropped++;
        return false;
    }
    return true;
}

bool qz_link_notice(QzLinkState *l, uint8_t severity, const char *text)
{
    if (!l->notice_clock_set) {
        l->notice_tokens = QZ_NOTICE_BURST;
        l->notice_refill_us = l->tick_us;
        l->notice_clock_set = true;
    }
    uint64_t periods = (l->tick_us - l->notice_refill_us) / QZ_NOTICE_PERIOD_US;
    if (periods > 0u) {
        uint64_t tokens = l->notice_tokens + periods;
        l->notice_tokens = (uint8_t)(tokens < QZ_NOTICE_BURST ? tokens : QZ_NOTICE_BURST);
        l->notice_refill_us += periods * QZ_NOTICE_PERIOD_US;
    }
    if (l->notice_tokens == 0u || !push(&l->notices, QZ_NOTICE_QUEUE, severity, text)) {
        l->stats.tx_notices_limited++;
        return false;
    }
    l->notice_tokens--;
    return true;
}

void qz_text_init(QzText *t)
{
    t->n = 0;
    t->s[0] = '\0';
}

static void put(QzText *t, char c)
{
    if (t->n < QZ_TEXT_LEN) {
        t->s[t->n++] = c;
        t->s[t->n] = '\0';
    }
}

void qz_text_str(QzText *t, const char *s)
{
    while (*s != '\0') {
        put(t, *s++);
    }
}

static void put_uint(QzText *t, uint32_t v)
{
    char digits[10];
    int n = 0;
    do {
        digits[n++] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v != 0u && n < 10);
    while (n > 0) {
        put(t, digits[--n]);
    }
}

void qz_text_int(QzText *t, int32_t value)
{
    if (value < 0) {
        put(t, '-');
        put_uint(t, (uint32_t)(-(value + 1)) + 1u); /* INT32_MIN too */
    } else {
        put_uint(t, (uint32_t)value);
    }
}

void qz_text_fixed(QzText *t, float value, int decimals)
{
    if (isnan(value)) {
        qz_text_str(t, "nan");
        return;
    }
    if (value < 0.0f) {
        put(t, '-');
        value = -value;
    }
    if (!(value < 4.0e9f)) {
        qz_text_str(t, "inf");
        return;
    }
    decimals = decimals < 0 ? 0 : (decimals > 4 ? 4 : decimals);
    uint32_t scale = 1u;
    for (int i = 0; i < decimals; i++) {
        scale *= 10u;
    }
    /* Whole and fractional parts apart, so a large value does not overflow the scaled integer. */
    uint32_t whole = (uint32_t)value;
    uint32_t frac = (uint32_t)((value - (float)whole) * (float)scale + 0.5f);
    if (frac >= scale) {
        whole++;
        frac -= scale;
    }
    put_uint(t, whole);
    if (decimals > 0) {
        put(t, '.');
        for (uint32_t div = scale / 10u; div > 0u; div /= 10u) {
            put(t, (char)('0' + (frac / div) % 10u));
        }
    }
}

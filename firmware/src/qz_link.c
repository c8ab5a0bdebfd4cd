/* The link's state: signing, frames out, the reply and text queues, text building (qz_link_priv.h). */
#include "qz_link_priv.h"

#include <math.h>
#include <string.h>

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

/*
 * The link's private side: the only place that includes the MAVLink C library that
 * tools/mavgen.py generates into the build directory (pymavlink's common.xml).
 *
 * Only the re-entrant parts of the library are used: mavlink_frame_char_buffer with the buffers
 * below, the *_pack_status / *_encode_status packers with our own tx status, and the signing
 * helpers on our own signing state. The channel-table functions (mavlink_parse_char,
 * mavlink_get_channel_status, the plain *_pack) keep mutable statics and are never called; being
 * static inline, they are never emitted either (tools/check-arm-objects.sh would see them).
 */
#ifndef QZ_LINK_PRIV_H
#define QZ_LINK_PRIV_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* MAVLink's CRC-16/MCRF4XX by table, one lookup per byte where the library's own crc_accumulate
 * spends a dozen shifts and masks; every frame in and out is checksummed byte by byte, so this is
 * most of a frame's cost. HAVE_CRC_ACCUMULATE is the library's hook for exactly this (checksum.h);
 * the table is in qz_link.c. */
extern const uint16_t qz_crc_table[256];
#define HAVE_CRC_ACCUMULATE
static inline void crc_accumulate(uint8_t data, uint16_t *crcAccum)
{
    *crcAccum = (uint16_t)((*crcAccum >> 8) ^ qz_crc_table[(uint8_t)(*crcAccum ^ data)]);
}

#include "common/mavlink.h"
#include "quetzal/qz_link.h"

enum {
    QZ_COMPONENT_ID = MAV_COMP_ID_AUTOPILOT1,
    QZ_REPLY_QUEUE = 32,          /* ACKs, PARAM_VALUEs, requested messages waiting for room */
    QZ_TEXT_QUEUE = 8,            /* the vehicle's own STATUSTEXTs waiting for room */
    QZ_NOTICE_QUEUE = 4,          /* STATUSTEXTs that answer received messages, waiting for room */
    QZ_NOTICE_BURST = 5,          /* answers said at once before the rate limit bites ... */
    QZ_NOTICE_PERIOD_US = 200000, /* ... then one per this period */
    QZ_TEXT_LEN = MAVLINK_MSG_STATUSTEXT_FIELD_TEXT_LEN
};

typedef enum {
    QZ_REPLY_ACK = 1,             /* COMMAND_ACK: c command, a result, b progress */
    QZ_REPLY_PARAM_VALUE = 2,     /* PARAM_VALUE: c table index */
    QZ_REPLY_MESSAGE = 3,         /* a message by id (REQUEST_MESSAGE): c message id */
    QZ_REPLY_MISSION_COUNT = 4,   /* MISSION_COUNT 0: a mission type */
    QZ_REPLY_FTP_NAK = 5,         /* FILE_TRANSFER_PROTOCOL NAK: c seq, a error, b session, d opcode */
    QZ_REPLY_MISSION_ACK = 6,     /* MISSION_ACK: a mission type, b MAV_MISSION_RESULT */
    QZ_REPLY_PING = 7,            /* PING answer: t1 its time_usec, t2 its seq */
    QZ_REPLY_TIMESYNC = 8         /* TIMESYNC answer: t1 our time (ns since boot), t2 its ts1 */
} QzReplyKind;

typedef struct {
    uint8_t kind;
    uint8_t target_system, target_component;
    uint8_t a, b, d;
    uint16_t c;
    int64_t t1, t2;
} QzReply;

typedef struct {
    uint8_t severity;             /* MAV_SEVERITY */
    char text[QZ_TEXT_LEN];       /* not NUL-terminated when full, as the message allows */
} QzTextReply;

/* A ring of STATUSTEXTs waiting for room in the downlink. */
typedef struct {
    QzTextReply item[QZ_TEXT_QUEUE];
    uint8_t head, count;
} QzTextQueue;

/* A byte stream's framing state (qz_link_frame.c): the bytes of a frame that has not wholly
 * arrived yet, and when the last byte came. */
typedef struct {
    uint8_t carry[MAVLINK_MAX_PACKET_LEN];
    uint16_t carry_len;
    uint64_t last_byte_us;
} QzFramer;

/* The bytes of one tick's transmission. */
typedef struct {
    uint8_t *buf;
    size_t cap;
    size_t len;
} QzTx;

typedef struct {
    /* mavlink_message_t is packed; aligned here so the payload's fields are at their natural
     * alignment for the decoders (a Cortex-M4 faults on unaligned float loads). */
    _Alignas(8) mavlink_message_t rx_msg;  /* the frame qz_link_next returned, until its next call */
    _Alignas(8) mavlink_message_t tx_msg;  /* the frame being packed */
    mavlink_status_t tx_status;   /* .signing points at signing while it is on (set each tick) */
    mavlink_signing_t signing;
    mavlink_signing_streams_t streams;
    bool signing_on;
    /* Replays across restarts and evictions (qz_link_rx.c): a stream not in the table must be newer
     * than stream_floor_10us, which starts at the stored newest timestamp and rises by each evicted
     * stream's last one. */
    uint64_t stream_floor_10us;
    uint64_t stream_seen_us[MAVLINK_MAX_SIGNING_STREAMS]; /* tick time each stream last verified */
    uint64_t newest_10us;         /* the newest timestamp accepted */
    uint64_t tick_us;             /* this tick's time */
    uint64_t saved_10us;          /* newest_10us as the store last took it */
    uint64_t sign_saved_us;       /* tick time of that save */
    bool sign_saved_once;
    bool sign_save_failed;
    bool sign_save_soon;          /* a signed command or parameter set was accepted since */
    bool sign_clock_set;
    uint64_t sign_base_10us;      /* signing time at the tick time sign_base_us */
    uint64_t sign_base_us;
    uint8_t system_id;
    QzLinkStats stats;
    uint8_t reply_head, reply_count;
    uint8_t notice_tokens;
    uint64_t notice_refill_us;    /* tick time of the last token added */
    bool notice_clock_set;
    uint64_t next_due_us[QZ_STREAM_COUNT]; /* telemetry schedule, tick time */
    bool schedule_set;
    /* Derived from the SR_* rates, again on every tick in which a parameter changed (the only way
     * the rates change), so a tick with nothing due costs no scan and no division. */
    uint64_t period_us[QZ_STREAM_COUNT];
    uint8_t streams_on;           /* bit per stream whose rate is above 0 */
    uint8_t streams_off;          /* bit per stream that was off at the last scan */
    uint64_t streams_due_us;      /* earliest next_due_us of the streams after the heartbeat that are on */
    uint64_t last_tick_us;        /* the previous tick's time (an off stream's next_due_us) */
    int32_t param_list_next;      /* next index of a PARAM_REQUEST_LIST being streamed; -1 none */
    uint8_t param_list_system, param_list_component;
    uint64_t unsigned_notice_us;  /* last STATUSTEXT about rejected unsigned messages */
    bool unsigned_noticed;
    bool params_changed;          /* a parameter changed this tick */
    bool hb_armed;                /* the armed bit of the last HEARTBEAT sent */
    /* The buffers last, the counters and schedule above within short load offsets. */
    QzReply reply[QZ_REPLY_QUEUE];
    /* Two queues so that what a sender provokes can never crowd out what the vehicle must say (a
     * failsafe, a kill, an arming refusal): texts go out before replies, notices after them, and
     * notices are rate-limited (a token per QZ_NOTICE_PERIOD_US, at most QZ_NOTICE_BURST). */
    QzTextQueue texts;
    QzTextQueue notices;
    QzFramer framer;              /* the byte stream's; datagrams need none */
} QzLinkState;

_Static_assert(QZ_STREAM_COUNT <= 8, "streams_on and streams_off hold a bit per stream");
_Static_assert(sizeof(QzLinkState) <= sizeof(QzLink), "QzLink storage is too small: raise QZ_LINK_STORAGE_WORDS");
_Static_assert(_Alignof(QzLinkState) <= _Alignof(QzLink), "QzLink storage is not aligned enough");

static inline QzLinkState *qz_link_state(QzLink *link) { return (QzLinkState *)(void *)link->storage; }
static inline const QzLinkState *qz_link_cstate(const QzLink *link)
{
    return (const QzLinkState *)(const void *)link->storage;
}

/* qz_link.c */
void qz_link_init(QzLinkState *l, uint8_t system_id);
/* A key whose 32 bytes are all the same (all zero among them) is a placeholder, not a secret: false,
 * signing unchanged. Else signing on (key32 NULL: off), with our clock at max(now, floor) and
 * nothing at or before floor_10us (the stored newest timestamp, 0: none) accepted. */
bool qz_link_set_key(QzLinkState *l, const uint8_t *key32, uint64_t now_10us, uint64_t floor_10us);
/* Start of a tick: the signing clock follows the tick time; pointers into the state are renewed
 * (the port may have moved the node between ticks). */
void qz_link_begin_tick(QzLinkState *l, uint64_t time_us);
/* Room for one frame of at most max_payload bytes (signature included when signing). */
bool qz_link_room(const QzLinkState *l, const QzTx *tx, size_t max_payload);
/* Serialises l->tx_msg into tx (after qz_link_room said yes). */
void qz_link_emit(QzLinkState *l, QzTx *tx);
/* Queues a reply; false (and counted) when the queue is full. */
bool qz_link_reply(QzLinkState *l, const QzReply *reply);
/* Queues a STATUSTEXT the vehicle says of itself (its state, failsafes, kills, refusals of an
 * authenticated command), cut at 50 characters; false (and counted) when the queue is full. */
bool qz_link_text(QzLinkState *l, uint8_t severity, const char *text);
/* Queues a STATUSTEXT that answers a received message whoever sent it (an unknown parameter, a
 * rejected unsigned message): rate-limited, sent after the vehicle's own texts and the replies;
 * false (and counted in tx_notices_limited) when limited or the queue is full. */
bool qz_link_notice(QzLinkState *l, uint8_t severity, const char *text);
/* The next queued STATUSTEXT of q, or NULL; qz_text_pop takes it off after it was sent. */
static inline const QzTextReply *qz_text_peek(const QzTextQueue *q)
{
    return q->count > 0u ? &q->item[q->head] : NULL;
}
static inline void qz_text_pop(QzTextQueue *q)
{
    if (q->count > 0u) {
        q->head = (uint8_t)((q->head + 1u) % QZ_TEXT_QUEUE);
        q->count--;
    }
}

/* qz_link_frame.c: the next whole, CRC-checked frame into msg (true), *pos after it; whatever
 * fails a check is abandoned and the bytes after its start byte are scanned again.
 * qz_frame_datagram: d[0..n) is one datagram, in which every frame is whole.
 * qz_frame_stream: rx[0..n) continues a byte stream (n = 0: a tick with no byte, when an incomplete
 * frame held for QZ_LINK_FRAME_IDLE_US is given up). Bad checksums count in *crc_errors. */
void qz_frame_reset(QzFramer *f);
bool qz_frame_datagram(const uint8_t *d, size_t n, size_t *pos, mavlink_message_t *msg, uint32_t *crc_errors);
bool qz_frame_stream(QzFramer *f, const uint8_t *rx, size_t n, size_t *pos, uint64_t time_us,
                     mavlink_message_t *msg, uint32_t *crc_errors);

/* qz_link_rx.c: the next message of rx[*pos..len) (a datagram, or the stream's next bytes) in
 * l->rx_msg and true, *authenticated false only for an unsigned frame while signing is on. Frames
 * with a bad signature or a replayed timestamp are counted and skipped. */
bool qz_link_next(QzLinkState *l, const uint8_t *rx, size_t len, size_t *pos, bool datagram, uint64_t time_us,
                  bool *authenticated);

/* Text building without printf (the core has no stdio): a bounded, NUL-terminated line. */
typedef struct {
    char s[QZ_TEXT_LEN + 1];
    size_t n;
} QzText;
void qz_text_init(QzText *t);
void qz_text_str(QzText *t, const char *s);
void qz_text_int(QzText *t, int32_t value);
/* value with `decimals` (0..4) digits after the point, rounded; "nan" / "inf" spelled out. */
void qz_text_fixed(QzText *t, float value, int decimals);

#endif

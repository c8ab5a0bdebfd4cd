/*
 * Frames in: MAVLink 2 (and 1) framing with the library's re-entrant parser, then our own
 * signature policy. The parser runs without signing state, so it only frames and checks the CRC;
 * signatures are verified here with mavlink_signature_check on the link's own signing and stream
 * tables, which lets a forged signature and a replayed timestamp be counted apart.
 */
#include "qz_link_priv.h"

#include <string.h>

/* A frame that carries a signature: verified, counted by failure kind. */
static bool verify(QzLinkState *l, const mavlink_message_t *msg)
{
    if (mavlink_signature_check(&l->signing, &l->streams, msg)) {
        return true;
    }
    if (l->signing.last_status == MAVLINK_SIGNING_STATUS_REPLAY ||
        l->signing.last_status == MAVLINK_SIGNING_STATUS_OLD_TIMESTAMP) {
        l->stats.rx_replayed++;
    } else {
        l->stats.rx_bad_signature++;
    }
    return false;
}

bool qz_link_next(QzLinkState *l, const uint8_t *rx, size_t len, size_t *pos, bool *authenticated)
{
    while (*pos < len) {
        uint8_t c = rx[(*pos)++];
        l->stats.rx_bytes++;
        uint8_t r = mavlink_frame_char_buffer(&l->rx_work, &l->rx_status, c, &l->rx_msg, NULL);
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

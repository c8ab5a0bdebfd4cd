/*
 * Seed inputs for fuzz_node (format: fuzz_node.c), built with the generated MAVLink helpers:
 * ground sessions that arm, throttle up, test motors, calibrate, read and set parameters,
 * request messages, plus FTP and garbage. Each is written for signing off (mode 0) and on
 * (mode 1: unsigned, or signed with a key that is not the target's, so signature checks run).
 * Usage: fuzz_corpus DIR. Exit status: 0 written, 2 bad usage or DIR not writable.
 */
#include <stdio.h>
#include <string.h>

#include "common/mavlink.h"

typedef struct {
    uint8_t buf[4096];
    size_t len;
    mavlink_status_t status;
    mavlink_signing_t signing;
} Seed;

enum { GCS = 255, GCS_COMP = MAV_COMP_ID_MISSIONPLANNER, NODE = 1 };

/* One tick's chunk holding the frame just packed. */
static void chunk(Seed *s, const mavlink_message_t *m)
{
    uint8_t frame[MAVLINK_MAX_PACKET_LEN];
    uint16_t n = mavlink_msg_to_send_buffer(frame, m);
    if (n <= 255 && s->len + 1 + n <= sizeof s->buf) {
        s->buf[s->len++] = (uint8_t)n;
        memcpy(s->buf + s->len, frame, n);
        s->len += n;
    }
}

static void heartbeat(Seed *s)
{
    mavlink_message_t m;
    mavlink_msg_heartbeat_pack_status(GCS, GCS_COMP, &s->status, &m, MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, 0, 0,
                                      MAV_STATE_ACTIVE);
    chunk(s, &m);
}

static void command(Seed *s, uint16_t cmd, float p1, float p2, float p3, float p4, float p5)
{
    mavlink_message_t m;
    mavlink_msg_command_long_pack_status(GCS, GCS_COMP, &s->status, &m, NODE, MAV_COMP_ID_AUTOPILOT1, cmd, 0, p1,
                                         p2, p3, p4, p5, 0, 0);
    chunk(s, &m);
}

static void manual(Seed *s, int16_t z)
{
    mavlink_message_t m;
    mavlink_msg_manual_control_pack_status(GCS, GCS_COMP, &s->status, &m, NODE, 0, 0, z, 0, 0, 0, 0, 0, 0, 0,
                                           0, 0, 0, 0, 0);
    chunk(s, &m);
}

static void param_set(Seed *s, const char *name, float value)
{
    char id[16] = {0};
    strncpy(id, name, sizeof id);
    mavlink_message_t m;
    mavlink_msg_param_set_pack_status(GCS, GCS_COMP, &s->status, &m, NODE, 1, id, value, MAV_PARAM_TYPE_REAL32);
    chunk(s, &m);
}

static void session(Seed *s, int which)
{
    mavlink_message_t m;
    uint8_t ftp[251] = {0};
    switch (which) {
    case 0: /* arm, throttle up, kill */
        heartbeat(s);
        manual(s, 0);
        command(s, MAV_CMD_COMPONENT_ARM_DISARM, 1, 0, 0, 0, 0);
        for (int k = 0; k < 5; k++) {
            heartbeat(s);
            manual(s, (int16_t)(200 * k));
        }
        command(s, MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196, 0, 0, 0);
        break;
    case 1: /* parameters */
        mavlink_msg_param_request_list_pack_status(GCS, GCS_COMP, &s->status, &m, NODE, 0);
        chunk(s, &m);
        param_set(s, "ESC_MAX_DUTY1", 9.0f);
        param_set(s, "ESC_MIN_DUTY2", 8.0f);
        param_set(s, "FS_LINK_TIMEOUT", 2.0f);
        param_set(s, "FS_LINK_ACTION", 1.0f);
        param_set(s, "EST_TYPE", 1.0f);
        param_set(s, "SR_ATTITUDE", 50.0f);
        break;
    case 2: /* motor test, calibration, message requests */
        heartbeat(s);
        command(s, MAV_CMD_DO_MOTOR_TEST, 3, MOTOR_TEST_THROTTLE_PERCENT, 15, 2, 0);
        heartbeat(s);
        command(s, MAV_CMD_PREFLIGHT_CALIBRATION, 1, 0, 0, 0, 0);
        command(s, MAV_CMD_REQUEST_MESSAGE, MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0);
        command(s, MAV_CMD_SET_MESSAGE_INTERVAL, MAVLINK_MSG_ID_ATTITUDE, 20000, 0, 0, 0);
        command(s, MAV_CMD_DO_FLIGHTTERMINATION, 1, 0, 0, 0, 0);
        break;
    default: /* mission, FTP, garbage */
        mavlink_msg_mission_request_list_pack_status(GCS, GCS_COMP, &s->status, &m, NODE, 1, 0);
        chunk(s, &m);
        ftp[3] = MAV_FTP_OPCODE_OPENFILERO;
        mavlink_msg_file_transfer_protocol_pack_status(GCS, GCS_COMP, &s->status, &m, 0, NODE, 1, ftp);
        chunk(s, &m);
        s->buf[s->len++] = 40;
        for (int i = 0; i < 40; i++) {
            s->buf[s->len++] = (uint8_t)(i % 3 == 0 ? MAVLINK_STX : 37 * i);
        }
        break;
    }
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: fuzz_corpus DIR\n");
        return 2;
    }
    for (int mode = 0; mode < 3; mode++) { /* 0: off; 1: on, unsigned; 2: on, signed with another key */
        for (int which = 0; which < 4; which++) {
            static Seed s;
            memset(&s, 0, sizeof s);
            s.buf[s.len++] = (uint8_t)(mode == 0 ? 0 : 1);
            if (mode == 2) {
                memset(s.signing.secret_key, 0x42, sizeof s.signing.secret_key); /* not the target's */
                s.signing.flags = MAVLINK_SIGNING_FLAG_SIGN_OUTGOING;
                s.signing.timestamp = 30000000000ull;
                s.status.signing = &s.signing;
            }
            session(&s, which);
            char path[4096];
            snprintf(path, sizeof path, "%s/seed-%d-%d", argv[1], mode, which);
            FILE *f = fopen(path, "wb");
            if (f == NULL || fwrite(s.buf, 1, s.len, f) != s.len || fclose(f) != 0) {
                fprintf(stderr, "fuzz_corpus: cannot write %s\n", path);
                return 2;
            }
        }
    }
    return 0;
}

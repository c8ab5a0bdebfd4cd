/*
 * libFuzzer target: arbitrary bytes through qz_node_step, over many ticks.
 *
 * Input: one mode byte, then chunks of [length byte][that many rx bytes], one chunk per 100 ms
 * tick (so the fuzzer also chooses how frames are split across ticks); ten silent ticks follow,
 * so the failsafe and the motor-test timeout run too.
 *   mode bit 0 set: signing on with kKey. Whatever the bytes (the seeds are signed with another
 *     key or not at all), the vehicle never arms and every ESC gets the stop pulse.
 *   mode bit 0 clear: signing off, anything valid may happen; the outputs stay finite, the pulses
 *     within the ESC limits in force, the tx within its capacity.
 * Any violation aborts, as does any ASan or UBSan report (the build sets both).
 */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "quetzal/qz_node.h"

static const uint8_t kKey[32] = {0x51, 0x75, 0x65, 0x74, 0x7a, 0x61, 0x6c, 0x20, 0x66, 0x75, 0x7a,
                                 0x7a, 0x20, 0x6b, 0x65, 0x79, 0x00, 0x01, 0x02, 0x03, 0x04, 0x05,
                                 0x06, 0x07, 0x08, 0x09, 0x0a, 0x0b, 0x0c, 0x0d, 0x0e, 0x0f};

static void require(int ok)
{
    if (!ok) {
        abort();
    }
}

static void check(const QzNode *node, const QzNodeOutputs *out, bool signing, size_t tx_capacity)
{
    const QzEscSettings *esc = &node->vehicle.settings.esc;
    require(out->tx_len <= tx_capacity);
    float stop_us = esc->stop_duty_pct * 1e4f / esc->rate_hz;
    float max_us = stop_us;
    for (int i = 0; i < QZ_MOTOR_COUNT; i++) {
        float m = esc->max_duty_pct[i] * 1e4f / esc->rate_hz;
        max_us = m > max_us ? m : max_us;
    }
    const QzQuat q = out->vehicle.estimate.q;
    require(q.w == q.w && q.x == q.x && q.y == q.y && q.z == q.z);
    for (int i = 0; i < QZ_MOTOR_COUNT; i++) {
        float p = out->vehicle.esc.pulse_us[i];
        require(p == p && p >= stop_us - 1e-3f && p <= max_us + 1e-3f);
        if (signing) {
            require(p == stop_us); /* no motor moves: not armed, no motor test */
        }
    }
    if (signing) {
        require(!out->vehicle.armed);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static QzNode node; /* big for a fuzzer thread's stack; the harness owns it, not the core */
    static uint8_t tx[QZ_NODE_TX_MIN_CAPACITY * 2];
    if (size < 1) {
        return 0;
    }
    bool signing = (data[0] & 1u) != 0;
    size_t capacity = (data[0] & 2u) ? QZ_NODE_TX_MIN_CAPACITY : sizeof tx;
    require(qz_node_init(&node, NULL, 1) == QZ_OK);
    if (signing) {
        qz_node_set_signing_key(&node, kKey, 30000000000ull);
    }
    QzNodeInputs in;
    memset(&in, 0, sizeof in);
    for (int i = 0; i < 3; i++) {
        in.gyro_counts[i] = 419;                  /* ~0 deg/s */
        in.acc_counts[i] = i == 2 ? 209 : 512;    /* level, at rest */
    }
    in.battery_v = 11.1f;
    in.battery_a = 1.0f;
    in.tx = tx;
    in.tx_capacity = capacity;
    QzNodeOutputs out;
    size_t pos = 1;
    int silent = 10;
    while (pos < size || silent-- > 0) {
        size_t chunk = 0;
        if (pos < size) {
            chunk = data[pos++];
            chunk = chunk < size - pos ? chunk : size - pos;
        }
        in.rx = chunk > 0 ? data + pos : NULL;
        in.rx_len = chunk;
        pos += chunk;
        qz_node_step(&node, &in, &out);
        check(&node, &out, signing, capacity);
        in.time_us += 100000u;
    }
    return 0;
}

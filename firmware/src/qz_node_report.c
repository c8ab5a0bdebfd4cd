/*
 * What follows the vehicle tick, said on the link: the supervisor's failsafes and motor-test
 * events, the gyro calibration fed its sample, and the ACK of an arm request (sent once qz_step
 * has tried it).
 */
#include "qz_node_report.h"
#include "qz_node_calibration.h"

/* After qz_step: what the supervisor did this tick, said on the link; the arm ACK. */
static void report_supervisor(QzNode *n, const QzSupervisorOutputs *so)
{
    QzLinkState *l = qz_node_link(n);
    if (so->failsafe >= 0) {
        QzText t;
        qz_text_init(&t);
        qz_text_str(&t, "Failsafe: ");
        qz_text_str(&t, qz_failsafe_name(so->failsafe));
        uint8_t action = n->vehicle.settings.supervisor.action[so->failsafe];
        qz_text_str(&t, action == QZ_SUP_ACTION_DISARM ? ", disarmed" : ", holding");
        qz_link_text(l, MAV_SEVERITY_CRITICAL, t.s);
    }
    if (so->events & QZ_SUP_EVENT_MOTOR_TEST_ENDED) {
        qz_link_text(l, MAV_SEVERITY_INFO, "Motor test done");
    }
    if (so->events & QZ_SUP_EVENT_MOTOR_TEST_REFUSED) {
        qz_link_text(l, MAV_SEVERITY_WARNING, "Motor test refused by the supervisor");
    }
}

void qz_node_after_step(QzNode *n, uint64_t time_us, QzVehicleOutputs *vo)
{
    report_supervisor(n, &vo->decision.supervisor);
    if (!vo->armed) {
        n->arm_request = false; /* refused, disarmed or failsafe: a new arm needs a new request */
    }
    if (n->calibrate_gyro_pending) {
        if (vo->armed) {
            qz_node_calibration_finish(n, MAV_RESULT_FAILED);
        } else {
            qz_node_calibration_tick(n, time_us, vo);
        }
    }
    /* Disarmed, the pre-arm state is said when it changes: which check an arm would fail now, or
     * that it would be granted (ground stations show SYS_STATUS's PREARM_CHECK bit; this says why).
     * At most once a second, so a check that flickers (a throttle at the arming limit, a tilt at
     * its threshold) cannot fill the text queue; the state it settles on is said then. */
    const int8_t blocker = vo->decision.arm_blocker;
    if (!vo->armed && blocker != n->arm_blocker_said &&
        (n->arm_blocker_said == -2 || time_us - n->arm_blocker_said_us >= 1000000u)) {
        QzText t;
        qz_text_init(&t);
        qz_text_str(&t, blocker < 0 ? "Prearm: ready to arm" : "Prearm: ");
        if (blocker >= 0) {
            qz_text_str(&t, qz_arm_check_name(blocker));
        }
        qz_link_text(qz_node_link(n), blocker < 0 ? MAV_SEVERITY_INFO : MAV_SEVERITY_NOTICE, t.s);
        n->arm_blocker_said = blocker;
        n->arm_blocker_said_us = time_us;
    }
    if (n->arm_ack_pending) {
        n->arm_ack_pending = false;
        qz_node_ack(n, MAV_CMD_COMPONENT_ARM_DISARM, vo->armed ? MAV_RESULT_ACCEPTED : MAV_RESULT_DENIED,
                    0u, n->arm_ack_system, n->arm_ack_component);
        if (!vo->armed) {
            QzText t;
            qz_text_init(&t);
            qz_text_str(&t, "Arm refused: ");
            qz_text_str(&t, vo->decision.supervisor.refused_check >= 0 ? qz_arm_check_name(vo->decision.supervisor.refused_check)
                                                              : "not allowed now");
            qz_link_text(qz_node_link(n), MAV_SEVERITY_WARNING, t.s);
        }
    }
}

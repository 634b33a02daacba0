/* lhvp-msgs: the payloads the executor and its peers exchange over
 * iceoryx2, as the Rust crate lays them out (#[repr(C)]). Generated
 * by `cargo run -p lhvp-gen-bindings` from crates/lhvp-msgs/src/types.rs:
 * do not edit. A peer declares each payload under its type name, with
 * this layout, or iceoryx2 refuses the connection. */

#ifndef LHVP_MSGS_H
#define LHVP_MSGS_H

#include <stdint.h>

/* The iceoryx2 type name of each payload. */
#define LHVP_TYPE_NAME_ODOMETRY "lhvp::OdometryMsg::v1"
#define LHVP_TYPE_NAME_JOINT_STATE "lhvp::JointStateMsg::v1"
#define LHVP_TYPE_NAME_JOINT_SETPOINT "lhvp::JointSetpointMsg::v1"
#define LHVP_TYPE_NAME_STATUS "lhvp::StatusMsg::v1"
#define LHVP_TYPE_NAME_TRIGGER "lhvp::TriggerMsg::v1"
#define LHVP_TYPE_NAME_PING "lhvp::PingMsg::v1"


/**
 * Joints a payload can carry.
 */
#define LHVP_MAX_JOINTS 8

/**
 * `<prefix>/base/odometry`: pose and twist of the base in `map`.
 */
typedef struct OdometryMsg {
  /**
   * Sequence number, +1 per message.
   */
  uint64_t seq;
  /**
   * Monotonic time of the measurement, ns (CLOCK_MONOTONIC).
   */
  uint64_t stamp_ns;
  /**
   * x in `map`, m.
   */
  double x_m;
  /**
   * y in `map`, m.
   */
  double y_m;
  /**
   * Heading, rad.
   */
  double yaw_rad;
  /**
   * Forward speed, m/s.
   */
  double v_mps;
  /**
   * Yaw rate, rad/s.
   */
  double yaw_rate_rps;
  /**
   * When it was published, ns (for latency measurement).
   */
  uint64_t publish_ns;
} OdometryMsg;

/**
 * `<prefix>/arm/joint_state`: measured joint positions and velocities.
 */
typedef struct JointStateMsg {
  /**
   * Sequence number.
   */
  uint64_t seq;
  /**
   * Monotonic time of the measurement, ns.
   */
  uint64_t stamp_ns;
  /**
   * Joints used (the rest are zero).
   */
  uint32_t n_joints;
  /**
   * Reserved, zero.
   */
  uint32_t reserved;
  /**
   * Positions, rad.
   */
  double q[LHVP_MAX_JOINTS];
  /**
   * Velocities, rad/s.
   */
  double qd[LHVP_MAX_JOINTS];
  /**
   * When it was published, ns.
   */
  uint64_t publish_ns;
} JointStateMsg;

/**
 * `<prefix>/arm/joint_setpoint`: commanded positions, velocities and
 * accelerations.
 */
typedef struct JointSetpointMsg {
  /**
   * Sequence number.
   */
  uint64_t seq;
  /**
   * The tick's time, ns.
   */
  uint64_t stamp_ns;
  /**
   * Joints used.
   */
  uint32_t n_joints;
  /**
   * Reserved, zero.
   */
  uint32_t reserved;
  /**
   * Positions, rad.
   */
  double q[LHVP_MAX_JOINTS];
  /**
   * Velocities, rad/s.
   */
  double qd[LHVP_MAX_JOINTS];
  /**
   * Accelerations, rad/s².
   */
  double qdd[LHVP_MAX_JOINTS];
  /**
   * Publish time of the newest odometry the tick had read, ns (0: none).
   */
  uint64_t odom_publish_ns;
  /**
   * Publish time of the newest joint state the tick had read, ns.
   */
  uint64_t joints_publish_ns;
  /**
   * Set when this odometry or joint state was first used by this tick
   * (bit 0: odometry, bit 1: joint state): the end-to-end latency
   * samples.
   */
  uint32_t fresh;
  /**
   * Reserved, zero.
   */
  uint32_t reserved2;
} JointSetpointMsg;

/**
 * `<prefix>/executor/status`: mode, step, view, counters, last fault.
 */
typedef struct StatusMsg {
  /**
   * Sequence number.
   */
  uint64_t seq;
  /**
   * Time, ns.
   */
  uint64_t stamp_ns;
  /**
   * Tick index.
   */
  uint64_t tick;
  /**
   * 0 Init, 1 Ready, 2 Running, 3 Holding, 4 Faulted.
   */
  uint8_t mode;
  /**
   * Hold reason (0 none, 1 stale odometry, 2 stale joints, 3 invalid
   * input, 4 no plan, 5 shutdown, 6 base off the path, 7 base jump,
   * 8 base dead).
   */
  uint8_t hold;
  /**
   * Fault (0 none, 1 limit violation, 2 driver dead).
   */
  uint8_t fault;
  /**
   * 1 when the executor has finished the patrol.
   */
  uint8_t finished;
  /**
   * Last base pose reached.
   */
  uint32_t step;
  /**
   * Views on time so far.
   */
  uint32_t views_on_time;
  /**
   * Views late so far.
   */
  uint32_t views_late;
  /**
   * Views missed so far (not adopted or overtaken).
   */
  uint32_t views_missed;
  /**
   * Plans adopted.
   */
  uint32_t adopted;
  /**
   * Plans late.
   */
  uint32_t late_plans;
  /**
   * Inputs rejected by validation.
   */
  uint32_t rejected;
  /**
   * Reserved, zero.
   */
  uint32_t reserved;
} StatusMsg;

/**
 * `<prefix>/camera/trigger`: a frame to keep.
 */
typedef struct TriggerMsg {
  /**
   * Sequence number.
   */
  uint64_t seq;
  /**
   * Time, ns.
   */
  uint64_t stamp_ns;
  /**
   * 1 a planned view, 2 a stream frame.
   */
  uint32_t kind;
  /**
   * The view's step (for kind 1).
   */
  uint32_t step;
} TriggerMsg;

/**
 * `<prefix>/bench/ping`: a stamp, for the raw publish→receive latency
 * between two processes (the reference of the latency benchmark).
 */
typedef struct PingMsg {
  /**
   * Sequence number.
   */
  uint64_t seq;
  /**
   * When it was published, ns.
   */
  uint64_t publish_ns;
} PingMsg;

#endif  /* LHVP_MSGS_H */

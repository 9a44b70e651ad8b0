#pragma once
// What the controller node is configured with: the controller, its reference and its gains.
// Plain data with no parser behind it; the bench reads it from a scenario file
// (sim/scenario/scenario.hpp), an ECU could as well take it from anywhere else.
#include <array>
#include <string_view>

#include "firmware/contouring/bound_function.hpp"
#include "firmware/contouring/contour.hpp"
#include "firmware/contouring/contouring_controller.hpp"
#include "firmware/control/joint_pd_controller.hpp"
#include "firmware/cycle/control_cycle.hpp"
#include "firmware/force_loop/force_loop.hpp"
#include "firmware/model/types.hpp"
#include "firmware/node/controller_kind.hpp"
#include "firmware/observers/adaptive_low_pass.hpp"
#include "firmware/observers/super_twisting_observer.hpp"

namespace exc {

// kJobs: the contour comes over the bus (JOB_HEADER, JOB_POINTS): none at start, so the node
// refuses to arm until a job is stored and selected.
enum class ReferenceKind { kHold, kJointMove, kLineContour, kPathContour, kJobs };

// The contouring controllers' observer: the preset's (Table 2: SMO for proposed and SMOC, ESO for
// ESOC) or one of the chatter-free variants of docs/controllers.md, which replace it.
enum class ObserverChoice : std::uint8_t { kPreset, kSuperTwisting, kFilteredSmo, kAdaptiveSmo };

struct ObserverChoiceInfo {
  ObserverChoice choice;
  std::string_view name;  // [controller].observer, and the run summary's "observer"
};
inline constexpr std::array<ObserverChoiceInfo, 4> kObserverChoices{{
    {ObserverChoice::kPreset, "preset"},
    {ObserverChoice::kSuperTwisting, "super_twisting"},
    {ObserverChoice::kFilteredSmo, "smo_filtered"},
    {ObserverChoice::kAdaptiveSmo, "smo_adaptive"},
}};

constexpr std::string_view observer_choice_name(ObserverChoice c) noexcept {
  for (const auto& i : kObserverChoices)
    if (i.choice == c) return i.name;
  return "?";
}
// The choice of a name of the table; false (and `out` untouched) for any other name.
constexpr bool observer_choice_from_name(std::string_view name, ObserverChoice& out) noexcept {
  for (const auto& i : kObserverChoices)
    if (i.name == name) return out = i.choice, true;
  return false;
}

struct ControllerConfig {
  ControllerKind kind = ControllerKind::kJointPd;
  // The joint reference (hold, joint_move); q_initial is also the pose the node assumes before
  // the first measurement.
  ReferenceKind reference = ReferenceKind::kHold;
  Vec3 q_initial = Vec3::Zero();  // rad
  Vec3 q_target = Vec3::Zero();   // rad (equal to q_initial for a hold)
  double move_start = 0, move_time = 1;  // s
  // The contour reference (line_contour, path_contour; unused for kJobs) and the contouring
  // controllers' settings.
  Contour contour;
  TaskFrameMode task_frame = TaskFrameMode::kMoving;
  bool barrier_fault = true;  // a barrier crossing is a fault (true) or only recorded
  JointPdGains pd;
  double velocity_filter = 0.005;  // s, joint_pd's encoder-difference filter
  std::array<BoundFunction, 3> bounds{};  // b_n (m), b_t (m), b_phi (rad), contouring controllers
  double barrier_weight = 1e-6;           // m^2/s^2, mu of the barrier law
  double barrier_clamp_fraction = 0.01;   // delta: barrier term held at (1 - delta) b
  ForceLoopConfig force_loop;
  ObserverForceInput observer_input = ObserverForceInput::kMeasured;
  ObserverChoice observer = ObserverChoice::kPreset;
  SuperTwistingObserverConfig super_twisting;
  double smo_output_filter = 0.001;  // s, the filtered SMO's v low-pass (eq. (O4))
  // The adaptive SMO's low-pass of d_hat (eq. (O5)), and the time constant of the force loop's
  // F_d' filter with it, in place of force_loop.rate_filter_time_constant: its d_hat is smooth
  // already (docs/controllers.md).
  AdaptiveLowPassConfig smo_adaptive{3.0, 0.025, 10.0};
  double smo_adaptive_rate_filter = 0.0005;  // s

  bool contouring() const noexcept { return kind != ControllerKind::kJointPd; }
  bool follows_contour() const noexcept {
    return reference == ReferenceKind::kLineContour || reference == ReferenceKind::kPathContour ||
           reference == ReferenceKind::kJobs;
  }
};

}  // namespace exc

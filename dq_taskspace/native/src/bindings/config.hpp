// The configuration dicts of native/__init__.py (_law_config, _trajectory_config, the
// controller's config) into the core's plain structs: the only place that reads a py::dict.
#pragma once

#include <pybind11/pybind11.h>

#include "control/controller.hpp"
#include "laws/law.hpp"
#include "trajectories/trajectory.hpp"
#include "robot/geometry.hpp"

namespace dqt {
namespace py = pybind11;

void read_law(const py::dict& cfg, Law& law);
// kind, ramp and the data of a pose, line, circle or figure-eight trajectory (not the joint
// route, whose kinematics the Controller owns) or of a constant pose (TRAJ_CONST: "xs")
void read_cartesian_trajectory(const py::dict& cfg, Trajectory& tr);
ControllerConfig read_controller_config(const py::dict& cfg);
// the whole-arm rows' data (qp/constraints/whole_arm.py native_config)
std::shared_ptr<WholeArmConfig> read_whole_arm(const py::dict& cfg);

}  // namespace dqt

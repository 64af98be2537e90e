// The Python module: receives a Pinocchio model as a text archive and returns serialized
// CasADi functions, so that no C++ CasADi or Pinocchio type crosses the binding.
#include "bridge.hpp"
#include "external.hpp"

#include <nanobind/nanobind.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <pinocchio/serialization.hpp>

#include <casadi/config.h>

#include <stdexcept>

namespace nb = nanobind;
using namespace spacetime_bridge;

namespace {

const std::vector<std::string> kFunctions = {
    "forward_dynamics", "inverse_dynamics", "mass_matrix",     "nonlinear_effects",
    "generalized_gravity", "kinetic_energy", "potential_energy", "center_of_mass",
    "integrate",        "difference",       "frame_placement", "frame_velocity",
    "frame_acceleration", "frame_jacobian"};

// name: one of kFunctions; frame_id and reference matter for the frame_* functions only.
std::string build(const std::string & model_text, const std::string & name, long frame_id,
                const std::string & reference) {
  pinocchio::Model model;
  try {
    model.loadFromString(model_text);
  } catch (const std::exception & e) {
    throw std::invalid_argument(std::string("the model archive could not be read: ") + e.what());
  }
  const ModelSX model_sx = model.cast<SX>();
  casadi::Function f = build_dynamics(model_sx, name);
  if (f.is_null()) f = build_kinematics(model_sx, name, frame_id, reference);
  if (f.is_null()) throw std::invalid_argument("unknown function '" + name + "'");
  return f.serialize();  // printable ASCII: travels as a Python str
}

// The model function `name` as external functions of this library: the slot k of
// "spacetime_ext<k>" (see external.cpp).
long register_external_from_text(const std::string & model_text, const std::string & name) {
  pinocchio::Model model;
  try {
    model.loadFromString(model_text);
  } catch (const std::exception & e) {
    throw std::invalid_argument(std::string("the model archive could not be read: ") + e.what());
  }
  return register_external(model, name);
}

}  // namespace

NB_MODULE(_bridge, m) {
  m.doc() = "Pinocchio's algorithms on CasADi SX, returned as serialized casadi.Function objects.";
  m.def("build", &build, nb::arg("model_text"), nb::arg("name"), nb::arg("frame_id") = -1,
        nb::arg("reference") = "local_world_aligned",
        "Serialized casadi.Function `name` of the model given as Pinocchio's text archive.");
  m.def("register_external", &register_external_from_text, nb::arg("model_text"), nb::arg("name"),
        "Slot k of the external function spacetime_ext<k> (casadi.external, this library's path) "
        "that evaluates `name` (inverse_dynamics, forward_dynamics) of the model, with its "
        "analytical derivatives.");
  m.def("_external_tensor_order", &set_tensor_order, nb::arg("order"));
  m.attr("EXTERNAL_SLOTS") = external_slots();
  m.attr("FUNCTIONS") = kFunctions;
  m.attr("PINOCCHIO_VERSION") = PINOCCHIO_VERSION;
  m.attr("CASADI_VERSION") = CASADI_VERSION_STRING;
}

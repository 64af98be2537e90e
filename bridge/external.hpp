// The bridge's numeric side: Pinocchio's algorithms on double, reached by CasADi as external
// functions (CasADi's C API for functions in a shared library) exported by this very library.
// Kept apart from bridge.hpp so that external.cpp never sees Pinocchio's SX instantiations.
#pragma once

#include <pinocchio/multibody.hpp>

#include <string>

namespace spacetime_bridge {

// Registers a model function in a free slot and returns the slot's index k: afterwards the
// library exports it as the external function "spacetime_ext<k>" (`casadi.external(name, path
// of this library)`), whose Jacobian, forward and reverse sweeps and, for the dynamics, the
// Jacobian of its reverse sweep (the exact Hessian of lambda^T f) CasADi finds by its naming
// convention (jac_, fwd<n>_, adj<n>_, jac_adj1_ + the name).
// name: "inverse_dynamics" or "forward_dynamics". Throws std::invalid_argument for a model with
// a joint whose configuration is neither its velocity's integral nor a quaternion.
long register_external(const pinocchio::Model & model, const std::string & name);

// How many slots the library has (each registered function takes one for the process's life).
long external_slots();

// The index order of Pinocchio's second-order tensors (bits: 1 d2tau/dq2, 2 d2tau/dqdv, 4 dM/dq
// read transposed); the default, 2, is the one the tests pin down. For the tests only.
void set_tensor_order(int order);

}  // namespace spacetime_bridge

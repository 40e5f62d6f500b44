#pragma once
// Umbrella header of the QP solvers: settings, the dense and the LTI-chain dual active-set solvers,
// and the solver-independent KKT / Farkas checks.

#include "safeteleop/qp/dense_solver.hpp"
#include "safeteleop/qp/kkt.hpp"
#include "safeteleop/qp/lti_chain_solver.hpp"
#include "safeteleop/qp/problem.hpp"
#include "safeteleop/qp/settings.hpp"

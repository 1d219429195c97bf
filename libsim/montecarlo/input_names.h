// seedsim::montecarlo — human-readable names of toleranced inputs, for plots:
// the stage and part a target names, then the target itself, e.g.
//   "r.xchain.xdiff.r2"                -> "diff amp R2 (r.xchain.xdiff.r2)"
//   "v.xchain.xenv.xu1.vos"            -> "envelope U1 offset (v.xchain.xenv.xu1.vos)"
//   "sensors.mismatch.sensitivity_rel" -> "sensor mismatch: sensitivity (sensors.mismatch.sensitivity_rel)"
// Stages are the instances of netlists/chain.cir (xdiff, xlpf, xbias, xenv,
// xrc); an instance not known here is shown by its name. A target with no
// readable form is returned unchanged.
//
// Thread-safety: pure function.
#pragma once

#include <string>

namespace seedsim::montecarlo {

std::string InputLabel(const std::string& target);

}  // namespace seedsim::montecarlo

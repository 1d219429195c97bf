// seedsim::circuit temperature: the circuit temperature a bench runs at.
//
// ngspice evaluates every temperature-dependent model (resistor TC1/TC2,
// diode IS/VJ, the op-amp macro-models' offset drift, ...) at the circuit
// temperature; seedsim sets it with a `.temp` card it writes itself (never
// from scene text). At ngspice's nominal 27 °C no card is written, so a bench
// read at the default temperature gets exactly the netlist it had before the
// temperature input existed (the same readings bit for bit).
//
// Thread-safety: pure functions.
#pragma once

#include <string>
#include <vector>

namespace seedsim::circuit {

// ngspice's nominal temperature (TNOM and the default TEMP), °C.
inline constexpr double kNominalTemperatureC = 27.0;
// The range a scene may ask for, °C: the industrial/automotive range over
// which the shipped models' data sheets give their drift.
inline constexpr double kMinTemperatureC = -40.0;
inline constexpr double kMaxTemperatureC = 125.0;

// The netlist lines that set the circuit temperature to `temperature_c`, °C:
// empty at kNominalTemperatureC, else one `.temp` card. Throws
// std::invalid_argument outside [kMinTemperatureC, kMaxTemperatureC] or
// when not finite.
std::vector<std::string> TemperatureLines(double temperature_c);

}  // namespace seedsim::circuit

// The temperature path (circuit/temperature.h) through the Chain the
// pipeline uses: ngspice's circuit temperature moves a resistor by its TC1
// and TC2, also after an `alter` (how Monte Carlo sets a part's value).
#include "circuit/temperature.h"

#include <gtest/gtest.h>

#include <stdexcept>

#include "circuit/chain.h"

namespace seedsim::circuit {
namespace {

constexpr double kTc1 = 3.9e-3;  // 1/K (a copper-like TC1: large, so a wrong temperature shows)
constexpr double kTc2 = 1.0e-5;  // 1/K²

// A bench with the two EXTERNAL sources a Chain drives, and a 1 V source
// across r1 = 1k with the tempcos above.
Chain MakeChain(double temperature_c) {
  Chain::Options o;
  o.bench_lines = {"* temperature test", "vsens1 s1 0 external", "vsens2 s2 0 external", "rs1 s1 0 1k",
                   "rs2 s2 0 1k",        "v1 a 0 dc 1",          "r1 a out 1k tc1=3.9e-3 tc2=1e-5",
                   "rload out 0 1e-3"};  // no .end: the Chain appends its lines, the engine the .end
  o.extra_netlist_lines = TemperatureLines(temperature_c);
  return Chain(o);
}

// The current through r1 (1 V across it, the 1 mΩ load aside), A.
double Current(Chain& c) { return -c.engine().Op({"i(v1)"}).at("i(v1)").real.at(0); }

TEST(Temperature, NominalWritesNoCard) {
  EXPECT_TRUE(TemperatureLines(kNominalTemperatureC).empty());
  ASSERT_EQ(TemperatureLines(85.0).size(), 1u);
  EXPECT_EQ(TemperatureLines(85.0)[0], ".temp 85");
  EXPECT_EQ(TemperatureLines(-12.5)[0], ".temp -12.5");
}

TEST(Temperature, OutOfRangeIsRefused) {
  EXPECT_THROW(TemperatureLines(-41.0), std::invalid_argument);
  EXPECT_THROW(TemperatureLines(126.0), std::invalid_argument);
  EXPECT_THROW(TemperatureLines(0.0 / 0.0), std::invalid_argument);
}

TEST(Temperature, ResistorMovesByItsTempcos) {
  Chain nominal = MakeChain(27.0);
  const double i27 = Current(nominal);
  EXPECT_NEAR(i27, 1.0 / (1000.0 + 1e-3), 1e-12);
  for (double t_c : {-40.0, 0.0, 77.0, 125.0}) {
    Chain hot = MakeChain(t_c);
    const double dt = t_c - 27.0;
    const double r_expected = 1000.0 * (1.0 + kTc1 * dt + kTc2 * dt * dt);
    const double r_measured = 1.0 / Current(hot) - 1e-3;
    EXPECT_NEAR(r_measured, r_expected, 1e-6 * r_expected) << t_c << " °C";
    // Not the nominal value: the card reached ngspice.
    EXPECT_GT(std::abs(r_measured - 1000.0), 1.0) << t_c << " °C";
  }
}

TEST(Temperature, AlteredResistorKeepsItsTempco) {
  Chain hot = MakeChain(77.0);
  hot.SetParams({{"r1", 2000.0}});
  const double dt = 50.0;
  const double r_expected = 2000.0 * (1.0 + kTc1 * dt + kTc2 * dt * dt);
  EXPECT_NEAR(1.0 / Current(hot) - 1e-3, r_expected, 1e-6 * r_expected);
}

}  // namespace
}  // namespace seedsim::circuit

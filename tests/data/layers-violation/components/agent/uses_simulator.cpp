#include "spacemind/sim/simulator.hpp"  // rule 1: from backends/

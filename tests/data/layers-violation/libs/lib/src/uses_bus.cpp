#include "spacemind/core/bus.hpp"  // rule 2: a library on the bus

#include "router.hpp"  // rule 4: the skill gateway's private header

#include "spacemind/vlm/client.hpp"  // rule 5: core includes a library

// Violates rule 7: a program includes the agent's private step runner header.
#include "step.hpp"

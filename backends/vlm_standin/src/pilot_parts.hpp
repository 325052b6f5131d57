// The pilot's parts shared by its files (pilot.cpp: seeing, classifying, deciding; replies.cpp:
// the other calls' answers and the reply to a request), private to the stand-in.
#pragma once

#include <cmath>
#include <string>

#include "pilot.hpp"

namespace sm::standin {

std::string lower(std::string s);
inline bool has(const std::string& hay, const std::string& needle) { return hay.find(needle) != std::string::npos; }
inline double r2(double v) { return std::round(v * 100.0) / 100.0; }  // two decimals
// The inspection report the pilot writes from what it saw and what the prompt told it.
std::string inspection_report(const Prompt& p, const View& v);

}  // namespace sm::standin

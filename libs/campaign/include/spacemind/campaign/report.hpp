// A campaign's tables and plots, from its results database alone: laid out like the paper's
// Tables 4-7 (pass per condition, subtotals, navigation total and mean distance, inspection mean),
// plus routing agreement, overclaims and timings; beside them the paper's published numbers and,
// for the stress campaign, the reference's phase-E results. Every column names the model that made
// it; the stand-in is labelled as not a VLM.
#pragma once

#include <cmath>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "spacemind/campaign/results.hpp"

namespace sm::campaign {

struct Table {
  std::string name, title;  // name: the CSV file's stem
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::string note;
  std::string markdown() const;
  std::string csv() const;
};

struct Plot {
  std::string name, title, xlabel, ylabel;
  std::vector<std::string> x;
  std::vector<std::pair<std::string, std::vector<double>>> series;  // NaN: no point
  double ymin = 0, ymax = 1;
  std::string data() const;  // gnuplot data block
  std::string gnuplot(const std::string& data_file, const std::string& svg_file) const;
};

struct Report {
  std::string title, model_label;
  std::string protocol_label;  // the protocols, condition sets and inspection scorers of the finished episodes
  std::vector<Table> tables;
  std::vector<Plot> plots;
  std::string markdown() const;  // every table, and the plots as images
};

// published: campaigns/published/paper.json; reference_phase_e: the reference's phase-E rows (may be empty)
Report make_report(const nlohmann::json& meta, const std::vector<Row>& rows, const nlohmann::json& manifest,
                   const nlohmann::json& published, const std::vector<nlohmann::json>& reference_phase_e);

// The learning measures of a success curve (1 or 0 per episode, in order): the second half's mean
// minus the first's, the area under the running success rate (its mean), and the last five's mean
// minus the first five's (the halves under ten episodes). NaN where there are too few.
struct LearningMeasures {
  double gain = NAN, auc = NAN, last_minus_first = NAN;
};
LearningMeasures learning_measures(const std::vector<double>& successes);

// "stand-in (rule-based, not a VLM)" for the stand-in, else the served model id (or alias)
std::string model_label(const nlohmann::json& summary);

}  // namespace sm::campaign

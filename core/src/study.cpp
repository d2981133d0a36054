#include "granwave/core/study.hpp"

#include <algorithm>
#include <fstream>
#include <set>
#include <sstream>
#include <toml++/toml.h>

#include "case_table.hpp"
#include "granwave/core/errors.hpp"

namespace granwave {

namespace {
constexpr std::int64_t kMaxSeeds = 1000;
constexpr std::size_t kMaxRuns = 100000;

std::string text_of(const toml::node& n) {
  if (n.is_array() || n.is_table()) return n.is_array() ? "an array" : "a table";
  return toml_value_text(n);
}

toml::table parse_file(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in || std::filesystem::is_directory(file))
    throw InputError({{file.string(), "", "", "cannot read the file"}});
  std::ostringstream s;
  s << in.rdbuf();
  return parse_toml(s.str(), file.string());
}
}  // namespace

bool is_study_file(const std::filesystem::path& file) {
  if (!std::filesystem::is_regular_file(file)) return false;
  try {
    return parse_file(file).contains("study");
  } catch (const InputError&) {
    return false;  // (read_case then says what is wrong with it)
  }
}

Study read_study(const std::filesystem::path& file) {
  const std::string src = file.string();
  const toml::table root = parse_file(file);
  std::vector<Problem> problems;
  Study st;
  st.file = file;
  for (auto&& [k, _] : root)
    if (k.str() != "study" && k.str() != "sweep")
      problems.push_back({src, "[" + std::string(k.str()) + "]", "", "unknown section of a study file; known: [study], [sweep]"});
  const auto* study = root["study"].as_table();
  if (!study) throw InputError({{src, "[study]", "", "a study file needs a [study] table"}});
  for (auto&& [k, node] : *study) {
    const std::string key(k.str());
    if (key == "base") {
      if (const auto* s = node.as_string())
        st.base = file.parent_path() / s->get();
      else
        problems.push_back({src, "study.base", text_of(node), "must be a string: a case file, relative to the study file"});
    } else if (key == "seeds") {
      const auto* v = node.as_integer();
      if (!v || v->get() < 1 || v->get() > kMaxSeeds)
        problems.push_back({src, "study.seeds", text_of(node), "must be an integer from 1 to " + std::to_string(kMaxSeeds)});
      else
        st.seeds = v->get();
    } else if (key == "combine") {
      const auto* v = node.as_string();
      if (!v || (v->get() != "grid" && v->get() != "zip"))
        problems.push_back({src, "study.combine", text_of(node), "must be \"grid\" or \"zip\""});
      else
        st.zip = v->get() == "zip";
    } else {
      problems.push_back({src, "study." + key, text_of(node), "unknown key; known: base, seeds, combine"});
    }
  }
  if (st.base.empty()) problems.push_back({src, "study.base", "", "is required: the case file the study varies"});
  toml::table base;
  if (!st.base.empty()) {
    if (!std::filesystem::is_regular_file(st.base))
      problems.push_back({src, "study.base", st.base.string(), "no such case file"});
    else
      try {
        base = parse_file(st.base);
        (void)parse_case_table(base, st.base.string());
      } catch (const InputError& e) {
        problems.insert(problems.end(), e.problems().begin(), e.problems().end());
      }
  }
  // The axes: dotted case keys, each an array of values.
  std::vector<std::vector<const toml::node*>> values;
  std::set<std::string> known;
  for (const auto& d : case_key_docs()) known.insert(d.section + "." + d.key);
  if (const auto* sweep = root["sweep"].as_table()) {
    // The axes in the file's order (a TOML table is ordered by key).
    std::vector<std::pair<std::uint32_t, std::string>> order;
    for (auto&& [k, node] : *sweep) order.emplace_back(node.source().begin.line, std::string(k.str()));
    std::sort(order.begin(), order.end());
    for (const auto& [line, axis] : order) {
      const toml::node& node = *sweep->get(axis);
      const auto dot = axis.find('.');
      const auto* arr = node.as_array();
      if (dot == std::string::npos || dot == 0 || dot + 1 == axis.size())
        problems.push_back({src, "sweep." + axis, "", "an axis is a case key as section.key (granwave case --keys lists them)"});
      else if (axis == "system.seed")
        problems.push_back({src, "sweep." + axis, "", "seeds are study.seeds, not an axis"});
      else if (!known.count(axis))
        problems.push_back({src, "sweep." + axis, "", "is not a case key (granwave case --keys lists them)"});
      else if (!arr || arr->empty() || arr->size() > 10000)
        problems.push_back({src, "sweep." + axis, text_of(node), "must be an array of 1 to 10,000 values"});
      else {
        st.axes.push_back(axis);
        values.emplace_back();
        for (const auto& v : *arr) values.back().push_back(&v);
      }
    }
  } else if (root.contains("sweep")) {
    problems.push_back({src, "[sweep]", "", "must be a table of axes"});
  }
  if (st.zip)
    for (std::size_t a = 1; a < values.size(); ++a)
      if (values[a].size() != values[0].size())
        problems.push_back({src, "sweep." + st.axes[a], std::to_string(values[a].size()) + " values",
                            "under combine = \"zip\" every axis needs as many values as " + st.axes[0] + " (" +
                                std::to_string(values[0].size()) + ")"});
  if (!problems.empty()) throw InputError(problems);

  // The points: every combination (the last axis fastest), or the i-th values together.
  std::vector<std::vector<std::size_t>> combos;
  if (values.empty()) {
    combos.push_back({});
  } else if (st.zip) {
    for (std::size_t i = 0; i < values[0].size(); ++i) combos.emplace_back(values.size(), i);
  } else {
    std::size_t total = 1;
    for (const auto& v : values) {
      total *= v.size();
      if (total * static_cast<std::size_t>(st.seeds) > kMaxRuns)
        throw InputError({{src, "[sweep]", "", "makes more than " + std::to_string(kMaxRuns) + " runs with study.seeds"}});
    }
    for (std::size_t i = 0; i < total; ++i) {
      std::vector<std::size_t> idx(values.size());
      std::size_t r = i;
      for (std::size_t a = values.size(); a-- > 0;) {
        idx[a] = r % values[a].size();
        r /= values[a].size();
      }
      combos.push_back(idx);
    }
  }
  if (combos.size() * static_cast<std::size_t>(st.seeds) > kMaxRuns)
    throw InputError({{src, "[sweep]", "", "makes more than " + std::to_string(kMaxRuns) + " runs with study.seeds"}});
  const std::int64_t base_seed = base["system"]["seed"].value_or(std::int64_t{SystemOptions{}.seed});
  char name[32];
  for (std::size_t pi = 0; pi < combos.size(); ++pi) {
    StudyPoint pt;
    std::snprintf(name, sizeof name, combos.size() > 100 ? "p%04zu" : "p%02zu", pi);
    pt.name = name;
    toml::table t = base;
    for (std::size_t a = 0; a < st.axes.size(); ++a) {
      const auto& axis = st.axes[a];
      const auto dot = axis.find('.');
      const std::string section = axis.substr(0, dot), key = axis.substr(dot + 1);
      const toml::node& v = *values[a][combos[pi][a]];
      pt.parameters.emplace_back(axis, text_of(v));
      if (!t.contains(section)) t.insert(section, toml::table{});
      if (auto* sec = t[section].as_table()) {
        sec->insert_or_assign(key, v);
      } else {
        problems.push_back({src, "sweep." + axis, text_of(v), "the base case's [" + section + "] is not a table"});
      }
    }
    std::string label = src + " (" + pt.name;
    for (const auto& [a, v] : pt.parameters) label += ", " + a + " = " + v;
    for (std::int64_t r = 0; r < st.seeds; ++r) {
      toml::table tr = t;
      if (!tr.contains("system")) tr.insert("system", toml::table{});
      tr["system"].as_table()->insert_or_assign("seed", base_seed + r);
      try {
        pt.replicas.push_back(parse_case_table(tr, label + ", seed " + std::to_string(base_seed + r) + ")"));
      } catch (const InputError& e) {
        problems.insert(problems.end(), e.problems().begin(), e.problems().end());
        break;  // (the other seeds would say the same)
      }
    }
    st.points.push_back(std::move(pt));
  }
  if (!problems.empty()) throw InputError(problems);
  return st;
}

}  // namespace granwave

#include "graspml/eval/results.hpp"

#include "graspml/learn/blob.hpp"
#include "graspml/util/atomic_file.hpp"
#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"

namespace graspml::eval {

using nlohmann::json;

json CellResult::to_json() const {
  json j = {{"status", ok ? "ok" : "skipped"}};
  if (!ok) {
    j["reason"] = reason;
    return j;
  }
  j["n"] = n;
  j["correct"] = correct;
  j["confusion"] = {{confusion[0][0], confusion[0][1]}, {confusion[1][0], confusion[1][1]}};
  j["fold_n"] = fold_n;
  j["fold_correct"] = fold_correct;
  j["pred"] = pred;
  j["prob"] = prob.empty() ? json(nullptr) : learn::blob_f32(prob);
  return j;
}

CellResult CellResult::from_json(const json& j, const std::string& where) {
  CellResult c;
  try {
    const std::string status = learn::require(j, "status", where).get<std::string>();
    if (status == "skipped") {
      c.reason = j.value("reason", std::string());
      return c;
    }
    if (status != "ok") throw FormatError(where, "cell status '" + status + "': expected ok or skipped");
    c.ok = true;
    c.n = learn::require(j, "n", where).get<std::size_t>();
    c.correct = learn::require(j, "correct", where).get<std::size_t>();
    const json& cm = learn::require(j, "confusion", where);
    for (int a = 0; a < 2; ++a)
      for (int b = 0; b < 2; ++b) c.confusion[a][b] = cm.at(a).at(b).get<std::size_t>();
    c.fold_n = learn::require(j, "fold_n", where).get<std::vector<std::size_t>>();
    c.fold_correct = learn::require(j, "fold_correct", where).get<std::vector<std::size_t>>();
    c.pred = learn::require(j, "pred", where).get<std::string>();
    if (j.contains("prob") && !j["prob"].is_null()) c.prob = learn::unblob_f32(j["prob"], where + " prob");
  } catch (const json::exception& e) {
    throw FormatError(where, std::string("malformed cell: ") + e.what());
  }
  // Internal consistency: a cell whose counts disagree is never used.
  std::size_t sum = 0, hits = 0;
  for (auto& r : c.confusion)
    for (auto v : r) sum += v;
  hits = c.confusion[0][0] + c.confusion[1][1];
  if (sum != c.n || hits != c.correct || c.pred.size() != c.n || (!c.prob.empty() && c.prob.size() != c.n))
    throw FormatError(where, "cell counts are inconsistent (n " + std::to_string(c.n) + ", confusion sum " +
                                 std::to_string(sum) + ", predictions " + std::to_string(c.pred.size()) + ")");
  return c;
}

json Results::identity() const {
  json units_j = json::array();
  for (const auto& u : units)
    units_j.push_back({{"id", u.id}, {"label", u.label}, {"dataset", u.dataset}, {"part", u.part},
                       {"protocol", u.protocol}, {"n", u.truth.size()}, {"truth", u.truth}});
  return {{"provenance", provenance},
          {"grid", {{"features", features}, {"classifiers", classifiers}, {"units", units_j}}}};
}

json Results::to_json() const {
  json j = {{"format", kResultsFormatName}, {"format_version", kResultsFormatVersion}};
  json id = identity();
  j["provenance"] = id["provenance"];
  j["grid"] = id["grid"];
  if (shard_k > 0) j["shard"] = {{"k", shard_k}, {"n", shard_n}};
  json cs = json::array();
  for (const auto& [i, c] : cells) {
    const std::size_t C = classifiers.size(), U = units.size();
    json cj = {{"unit", units[(i / C) % U].id}, {"feature", features[i / C / U]}, {"classifier", classifiers[i % C]}};
    cj.update(c.to_json());
    cs.push_back(std::move(cj));
  }
  j["cells"] = std::move(cs);
  return j;
}

Results Results::from_json(const json& j, const std::string& where) {
  if (!j.is_object() || j.value("format", std::string()) != kResultsFormatName)
    throw FormatError(where, std::string("not an eval results file (expected format \"") + kResultsFormatName + "\")");
  const int v = j.value("format_version", 0);
  if (v < 1 || v > kResultsFormatVersion)
    throw FormatError(where, "eval results format_version " + std::to_string(v) + " is not supported (this tool reads " +
                                 std::to_string(kResultsFormatVersion) + ")");
  Results r;
  try {
    r.provenance = learn::require(j, "provenance", where);
    const json& g = learn::require(j, "grid", where);
    r.features = g.at("features").get<std::vector<std::string>>();
    r.classifiers = g.at("classifiers").get<std::vector<std::string>>();
    for (const auto& u : g.at("units")) {
      UnitInfo ui;
      ui.id = u.at("id").get<std::string>();
      ui.label = u.at("label").get<std::string>();
      ui.dataset = u.at("dataset").get<std::string>();
      ui.part = u.at("part").get<std::string>();
      ui.protocol = u.at("protocol");
      ui.truth = u.at("truth").get<std::string>();
      r.units.push_back(std::move(ui));
    }
    if (j.contains("shard")) {
      r.shard_k = j["shard"].at("k").get<int>();
      r.shard_n = j["shard"].at("n").get<int>();
    }
    std::map<std::string, std::size_t> uix, fix, cix;
    for (std::size_t i = 0; i < r.units.size(); ++i) uix[r.units[i].id] = i;
    for (std::size_t i = 0; i < r.features.size(); ++i) fix[r.features[i]] = i;
    for (std::size_t i = 0; i < r.classifiers.size(); ++i) cix[r.classifiers[i]] = i;
    std::size_t k = 0;
    for (const auto& c : learn::require(j, "cells", where)) {
      const std::string cw = where + ": cells[" + std::to_string(k++) + "]";
      const auto u = uix.find(c.at("unit").get<std::string>());
      const auto f = fix.find(c.at("feature").get<std::string>());
      const auto l = cix.find(c.at("classifier").get<std::string>());
      if (u == uix.end() || f == fix.end() || l == cix.end()) throw FormatError(cw, "cell outside the grid");
      CellResult cell = CellResult::from_json(c, cw);
      if (cell.ok && cell.n != r.units[u->second].truth.size())
        throw FormatError(cw, "cell has " + std::to_string(cell.n) + " samples, its unit " +
                                  std::to_string(r.units[u->second].truth.size()));
      r.cells[r.cell_index(u->second, f->second, l->second)] = std::move(cell);
    }
  } catch (const json::exception& e) {
    throw FormatError(where, std::string("malformed eval results: ") + e.what());
  }
  return r;
}

std::pair<int, int> parse_shard(const std::string& s) {
  const auto slash = s.find('/');
  int k = 0, n = 0;
  try {
    if (slash == std::string::npos) throw std::invalid_argument("no slash");
    std::size_t p1 = 0, p2 = 0;
    k = std::stoi(s.substr(0, slash), &p1);
    n = std::stoi(s.substr(slash + 1), &p2);
    if (p1 != slash || p2 != s.size() - slash - 1) throw std::invalid_argument("trailing");
  } catch (const std::exception&) {
    throw UsageError("--shard '" + s + "': expected K/N, e.g. 2/8");
  }
  if (n < 1 || k < 1 || k > n) throw UsageError("--shard " + s + ": need 1 <= K <= N");
  return {k, n};
}

Results read_results(const std::string& path) {
  return Results::from_json(util::parse_json_text(util::read_text(path), path), path);
}

std::string results_text(const Results& r) { return r.to_json().dump(1) + "\n"; }

}  // namespace graspml::eval

#include "graspml/data/describe.hpp"

#include <algorithm>
#include <cstdio>
#include <map>
#include <sstream>

#include "graspml/data/grasp_store.hpp"

namespace graspml::data {
using nlohmann::json;

json describe_grasp_file(const std::string& path) {
  GraspFileReader r(path);
  const HandSpec& h = r.hand();
  json d;
  d["file"] = path;
  d["format"] = kGraspFormatName;
  d["schema"] = std::to_string(kGraspSchemaMajor) + "." + std::to_string(r.schema_minor());
  d["hand"] = h.to_json();
  d["provenance"] = r.provenance().to_json();
  d["sequences"] = r.sequence_count();
  d["samples"] = r.sample_count();
  std::map<std::string, std::size_t> labels{{"stable", 0}, {"unstable", 0}, {"unlabelled", 0}};
  std::map<std::string, std::map<std::string, std::size_t>> groups;
  std::vector<std::int64_t> lengths;
  std::size_t with_pose = 0;
  for (const auto& s : r.sequences()) {
    ++labels[label_name(s.label)];
    ++groups["object"][s.object];
    ++groups["object_class"][s.object_class];
    ++groups["strategy"][s.strategy];
    ++groups["session"][s.session];
    lengths.push_back(s.length);
    with_pose += s.pose.has_value();
  }
  d["labels"] = labels;
  d["objects"] = groups["object"];
  d["object_classes"] = groups["object_class"];
  d["strategies"] = groups["strategy"];
  d["sessions"] = groups["session"];
  d["sequences_with_pose"] = with_pose;
  json len;
  if (!lengths.empty()) {
    std::sort(lengths.begin(), lengths.end());
    double sum = 0;
    for (auto l : lengths) sum += static_cast<double>(l);
    len["min"] = lengths.front();
    len["max"] = lengths.back();
    len["mean"] = sum / static_cast<double>(lengths.size());
    const std::size_t n = lengths.size();
    len["median"] = n % 2 ? static_cast<double>(lengths[n / 2])
                          : 0.5 * static_cast<double>(lengths[n / 2 - 1] + lengths[n / 2]);
  }
  d["sequence_length"] = len;
  return d;
}

std::string format_grasp_description(const json& d) {
  std::ostringstream o;
  const json& h = d["hand"];
  o << d["file"].get<std::string>() << ": grasp sequences (" << d["format"].get<std::string>() << " schema "
    << d["schema"].get<std::string>() << ")\n";
  o << "hand: " << h["name"].get<std::string>();
  if (!h["description"].get<std::string>().empty()) o << " — " << h["description"].get<std::string>();
  o << "\n";
  o << "sensors (" << h["sensors"].size() << "):\n";
  for (const auto& s : h["sensors"]) {
    o << "  " << s["name"].get<std::string>() << "  " << s["rows"].get<int>() << "x" << s["cols"].get<int>();
    if (s["full_scale"].get<double>() > 0) o << "  full scale " << s["full_scale"].get<double>() << " " << s["unit"].get<std::string>();
    if (!s["location"].get<std::string>().empty()) o << "  (" << s["location"].get<std::string>() << ")";
    if (s.contains("layout")) o << "  electrode layout of " << s["layout"].size();
    o << "\n";
  }
  o << "joints (" << h["joints"].size() << "):";
  for (const auto& j : h["joints"]) o << " " << j["name"].get<std::string>() << "[" << j["unit"].get<std::string>() << "]";
  o << "\n";
  o << "sequences: " << d["sequences"].get<std::size_t>() << "   samples: " << d["samples"].get<std::size_t>() << "\n";
  o << "labels: stable " << d["labels"]["stable"].get<std::size_t>() << ", unstable "
    << d["labels"]["unstable"].get<std::size_t>() << ", unlabelled " << d["labels"]["unlabelled"].get<std::size_t>() << "\n";
  for (const char* k : {"objects", "object_classes", "strategies", "sessions"}) {
    if (!d.contains(k)) continue;
    o << k << ":";
    for (auto it = d[k].begin(); it != d[k].end(); ++it)
      o << " " << (it.key().empty() ? "(none)" : it.key()) << " " << it.value().get<std::size_t>();
    o << "\n";
  }
  if (!d["sequence_length"].empty()) {
    const json& l = d["sequence_length"];
    char buf[160];
    std::snprintf(buf, sizeof buf, "sequence length: min %lld, median %.1f, mean %.1f, max %lld samples\n",
                  static_cast<long long>(l["min"].get<std::int64_t>()), l["median"].get<double>(),
                  l["mean"].get<double>(), static_cast<long long>(l["max"].get<std::int64_t>()));
    o << buf;
  }
  const json& p = d["provenance"];
  o << "provenance: " << p.value("source", "") << " (grasp-ml " << p.value("tool_version", "") << ", "
    << p.value("created", "") << ")\n";
  return o.str();
}

}  // namespace graspml::data

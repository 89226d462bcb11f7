#include "graspml/data/grasp_sequence.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <ctime>

#include "graspml/data/dataset.hpp"
#include "graspml/util/error.hpp"
#include "graspml/version.hpp"

namespace graspml::data {

std::string label_name(Label l) {
  switch (l) {
    case Label::Stable: return "stable";
    case Label::Unstable: return "unstable";
    default: return "unlabelled";
  }
}

std::optional<Label> parse_label(const std::string& text) {
  std::string t;
  for (char c : text)
    if (!std::isspace(static_cast<unsigned char>(c))) t += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (t == "stable" || t == "1" || t == "true" || t == "s") return Label::Stable;
  if (t == "unstable" || t == "0" || t == "false" || t == "u") return Label::Unstable;
  if (t == "unlabelled" || t == "unlabeled" || t == "-1" || t.empty() || t == "none") return Label::Unlabelled;
  return std::nullopt;
}

GraspSequence GraspSequence::for_hand(const HandSpec& hand) {
  GraspSequence s;
  s.tactile.resize(hand.sensors.size());
  return s;
}

TactileFrame GraspSequence::frame(const HandSpec& hand, std::size_t s, std::size_t t) const {
  const auto& spec = hand.sensors[s];
  const std::size_t n = static_cast<std::size_t>(spec.rows) * spec.cols;
  return TactileFrame(tactile[s].data() + t * n, spec.rows, spec.cols);
}

std::span<const float> GraspSequence::joint_vector(std::size_t joint_count, std::size_t t) const {
  return std::span<const float>(joints.data() + t * joint_count, joint_count);
}

void GraspSequence::push_sample(double t, const std::vector<std::span<const float>>& frames,
                                std::span<const float> joint_values) {
  if (tactile.size() < frames.size()) tactile.resize(frames.size());
  time.push_back(t);
  for (std::size_t s = 0; s < frames.size(); ++s) tactile[s].insert(tactile[s].end(), frames[s].begin(), frames[s].end());
  joints.insert(joints.end(), joint_values.begin(), joint_values.end());
}

void GraspSequence::validate(const HandSpec& hand, const std::string& where) const {
  const std::string ctx = where.empty() ? "sequence '" + id + "'" : where;
  if (id.empty()) throw DataError(ctx, "sequence has an empty id");
  const std::size_t T = time.size();
  if (T == 0) throw DataError(ctx, "sequence '" + id + "' has no samples");
  if (tactile.size() != hand.sensors.size())
    throw DataError(ctx, "sequence '" + id + "' has " + std::to_string(tactile.size()) + " sensors, hand '" +
                             hand.name + "' has " + std::to_string(hand.sensors.size()));
  for (std::size_t s = 0; s < tactile.size(); ++s) {
    const std::size_t n = static_cast<std::size_t>(hand.sensors[s].taxel_count());
    if (tactile[s].size() != T * n)
      throw DataError(ctx, "sequence '" + id + "' sensor '" + hand.sensors[s].name + "': " +
                               std::to_string(tactile[s].size()) + " taxel values, expected " + std::to_string(T) +
                               " samples x " + std::to_string(n));
    for (std::size_t k = 0; k < tactile[s].size(); ++k)
      if (!std::isfinite(tactile[s][k]))
        throw DataError(ctx, "sequence '" + id + "' sensor '" + hand.sensors[s].name + "' sample " +
                                 std::to_string(k / n) + " taxel " + std::to_string(k % n) + " is not finite");
  }
  if (joints.size() != T * hand.joints.size())
    throw DataError(ctx, "sequence '" + id + "': " + std::to_string(joints.size()) + " joint values, expected " +
                             std::to_string(T) + " samples x " + std::to_string(hand.joints.size()));
  for (std::size_t k = 0; k < joints.size(); ++k)
    if (!std::isfinite(joints[k]))
      throw DataError(ctx, "sequence '" + id + "' joint '" + hand.joints[k % hand.joints.size()].name + "' sample " +
                               std::to_string(k / hand.joints.size()) + " is not finite");
  for (std::size_t t = 0; t < T; ++t) {
    if (!std::isfinite(time[t])) throw DataError(ctx, "sequence '" + id + "' timestamp " + std::to_string(t) + " is not finite");
    if (t > 0 && time[t] < time[t - 1])
      throw DataError(ctx, "sequence '" + id + "': timestamps go backwards at sample " + std::to_string(t) + " (" +
                               std::to_string(time[t - 1]) + " then " + std::to_string(time[t]) + ")");
  }
  if (pose) {
    const Pose& p = *pose;
    for (double v : {p.x, p.y, p.z, p.qw, p.qx, p.qy, p.qz})
      if (!std::isfinite(v)) throw DataError(ctx, "sequence '" + id + "': pose is not finite");
  }
}

nlohmann::json Provenance::to_json() const {
  return {{"source", source}, {"tool_version", tool_version}, {"created", created}, {"extra", extra}};
}

Provenance Provenance::from_json(const nlohmann::json& j) {
  Provenance p;
  if (!j.is_object()) return p;
  p.source = j.value("source", "");
  p.tool_version = j.value("tool_version", "");
  p.created = j.value("created", "");
  if (j.contains("extra")) p.extra = j["extra"];
  return p;
}

std::string iso8601_now() {
  // $SOURCE_DATE_EPOCH (the reproducible-builds convention) fixes the time,
  // so that the same inputs and seed give byte-identical files.
  std::time_t t = std::time(nullptr);
  if (const char* e = std::getenv("SOURCE_DATE_EPOCH"); e && *e) t = static_cast<std::time_t>(std::strtoll(e, nullptr, 10));
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

Provenance Provenance::now(const std::string& source) {
  Provenance p;
  p.source = source;
  p.tool_version = kToolVersion;
  p.created = iso8601_now();
  return p;
}

std::size_t Dataset::sample_count() const {
  std::size_t n = 0;
  for (const auto& s : sequences) n += s.length();
  return n;
}

}  // namespace graspml::data

#include "graspml/data/ingest.hpp"

#include <fstream>
#include <iostream>
#include <iterator>
#include <set>
#include <sstream>
#include <unordered_map>

#include "graspml/data/csv.hpp"
#include "graspml/data/json_sample.hpp"
#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"
#include "graspml/util/strings.hpp"

namespace graspml::data {
using nlohmann::json;

namespace {

using util::join;
using util::substitute;

std::string get_string(const json& j, const char* key, const std::string& where, const std::string& fallback) {
  if (!j.contains(key)) return fallback;
  if (!j[key].is_string()) throw DataError(where, std::string("'") + key + "' must be a string");
  return j[key].get<std::string>();
}

}  // namespace

InputFormat parse_input_format(const std::string& f, const std::string& where) {
  if (f == "csv-long" || f == "csv") return InputFormat::CsvLong;
  if (f == "csv-wide") return InputFormat::CsvWide;
  if (f == "jsonl") return InputFormat::JsonLines;
  if (f == "rosbag") return InputFormat::RosBag;
  throw DataError(where, "format '" + f + "' is not one of csv-long, csv-wide, jsonl, rosbag");
}

IngestMapping IngestMapping::from_json(const json& j, const std::string& where) {
  if (!j.is_object()) throw DataError(where, "mapping must be a JSON object");
  static const std::set<std::string> known = {"format", "hand", "delimiter", "columns", "taxel_pattern", "sensors",
                                              "joint_pattern", "joints", "extra", "comment", "description",
                                              "rosbag"};
  for (auto it = j.begin(); it != j.end(); ++it)
    if (!known.count(it.key())) {
      std::string hint = util::did_you_mean(it.key(), std::vector<std::string>(known.begin(), known.end()));
      throw DataError(where, "unknown mapping key '" + it.key() + "'" + (hint.empty() ? "" : " (did you mean '" + hint + "'?)"));
    }
  IngestMapping m;
  if (j.contains("format")) {
    m.format = parse_input_format(get_string(j, "format", where, ""), where);
  }
  if (j.contains("hand")) {
    if (j["hand"].is_string()) m.hand = HandSpec::load(j["hand"].get<std::string>());
    else m.hand = HandSpec::from_json(j["hand"], where + " (hand)");
  }
  if (j.contains("delimiter")) {
    std::string d = get_string(j, "delimiter", where, ",");
    if (d == "\\t" || d == "tab") d = "\t";
    if (d.size() != 1) throw DataError(where, "delimiter must be one character");
    m.delimiter = d[0];
  }
  if (j.contains("columns")) {
    const json& c = j["columns"];
    if (!c.is_object()) throw DataError(where, "'columns' must be an object");
    static const std::set<std::string> cols = {"sequence", "time", "label", "object", "object_class",
                                               "strategy", "session", "pose"};
    for (auto it = c.begin(); it != c.end(); ++it)
      if (!cols.count(it.key())) {
        std::string hint = util::did_you_mean(it.key(), std::vector<std::string>(cols.begin(), cols.end()));
        throw DataError(where, "unknown column role '" + it.key() + "'" + (hint.empty() ? "" : " (did you mean '" + hint + "'?)"));
      }
    m.sequence_column = get_string(c, "sequence", where, m.sequence_column);
    m.time_column = get_string(c, "time", where, m.time_column);
    m.label_column = get_string(c, "label", where, m.label_column);
    m.object_column = get_string(c, "object", where, m.object_column);
    m.object_class_column = get_string(c, "object_class", where, m.object_class_column);
    m.strategy_column = get_string(c, "strategy", where, m.strategy_column);
    m.session_column = get_string(c, "session", where, m.session_column);
    if (c.contains("pose")) {
      if (!c["pose"].is_array() || c["pose"].size() != 7)
        throw DataError(where, "columns.pose must list 7 columns: x y z qw qx qy qz");
      for (const auto& p : c["pose"]) m.pose_columns.push_back(p.get<std::string>());
    }
  }
  m.taxel_pattern = get_string(j, "taxel_pattern", where, m.taxel_pattern);
  m.joint_pattern = get_string(j, "joint_pattern", where, m.joint_pattern);
  if (j.contains("sensors")) {
    if (!j["sensors"].is_object()) throw DataError(where, "'sensors' must map sensor names to column patterns");
    for (auto it = j["sensors"].begin(); it != j["sensors"].end(); ++it) {
      if (!it.value().is_string()) throw DataError(where, "sensors." + it.key() + " must be a column pattern string");
      m.sensor_patterns[it.key()] = it.value().get<std::string>();
    }
  }
  if (j.contains("joints")) {
    if (!j["joints"].is_object()) throw DataError(where, "'joints' must map joint names to columns");
    for (auto it = j["joints"].begin(); it != j["joints"].end(); ++it) {
      if (!it.value().is_string()) throw DataError(where, "joints." + it.key() + " must be a column name");
      m.joint_columns[it.key()] = it.value().get<std::string>();
    }
  }
  if (j.contains("extra")) {
    if (!j["extra"].is_array()) throw DataError(where, "'extra' must be a list of column names");
    for (const auto& e : j["extra"]) {
      if (!e.is_string()) throw DataError(where, "'extra' must be a list of column names");
      m.extra_columns.push_back(e.get<std::string>());
    }
  }
  if (j.contains("rosbag")) m.rosbag = rosbag::RosbagMapping::from_json(j["rosbag"], where);
  return m;
}

IngestMapping IngestMapping::load(const std::string& path) { return from_json(util::load_json_file(path), path); }

InputFormat detect_format(const std::string& path, const IngestMapping& m) {
  if (m.format) return *m.format;
  auto ends = [&](const char* s) { return path.size() >= std::strlen(s) && path.ends_with(s); };
  if (ends(".csv") || ends(".tsv") || ends(".csv.txt")) return InputFormat::CsvLong;
  if (ends(".jsonl") || ends(".ndjson") || ends(".json")) return InputFormat::JsonLines;
  if (ends(".bag")) return InputFormat::RosBag;
  throw UsageError(path + ": cannot tell the input format from the name; give a mapping with \"format\": "
                          "\"csv-long\" | \"csv-wide\" | \"jsonl\" | \"rosbag\"");
}

namespace {

/// Check mapping names against the hand, so a typo is reported before reading.
void check_mapping_names(const IngestMapping& m, const HandSpec& hand, const std::string& mapping_where) {
  for (const auto& [name, _] : m.sensor_patterns)
    if (!hand.sensor_index(name))
      throw DataError(mapping_where, "unknown sensor '" + name + "' (hand '" + hand.name + "' has: " +
                                         join(hand.sensor_names()) + ")");
  for (const auto& [name, _] : m.joint_columns)
    if (!hand.joint_index(name))
      throw DataError(mapping_where, "unknown joint '" + name + "' (hand '" + hand.name + "' has: " +
                                         join(hand.joint_names()) + ")");
}

// ------------------------------------------------------------------ CSV

struct CsvLayout {
  int sequence = -1, time = -1, label = -1, object = -1, object_class = -1, strategy = -1, session = -1;
  std::vector<int> pose;
  std::vector<std::vector<int>> taxels;  // [sensor][reading index]
  std::vector<int> joints;
  std::vector<std::pair<std::string, int>> extra;
  std::size_t width = 0;
};

CsvLayout layout_from_header(const std::vector<std::string>& header, const HandSpec& hand, const IngestMapping& m,
                             InputFormat fmt, const std::string& where) {
  CsvLayout L;
  L.width = header.size();
  std::unordered_map<std::string, int> col;
  for (std::size_t i = 0; i < header.size(); ++i) {
    if (!col.emplace(header[i], static_cast<int>(i)).second)
      throw DataError(where, "header names column '" + header[i] + "' twice");
  }
  auto find = [&](const std::string& name) {
    auto it = col.find(name);
    return it == col.end() ? -1 : it->second;
  };
  L.sequence = find(m.sequence_column);
  L.time = find(m.time_column);
  if (fmt == InputFormat::CsvLong) {
    if (L.sequence < 0) throw DataError(where, "header has no sequence column '" + m.sequence_column + "'");
    if (L.time < 0) throw DataError(where, "header has no time column '" + m.time_column + "'");
  }
  L.label = find(m.label_column);
  L.object = find(m.object_column);
  L.object_class = find(m.object_class_column);
  L.strategy = find(m.strategy_column);
  L.session = find(m.session_column);
  for (const auto& p : m.pose_columns) {
    int c = find(p);
    if (c < 0) throw DataError(where, "header has no pose column '" + p + "'");
    L.pose.push_back(c);
  }
  std::set<int> used;
  for (const auto& s : hand.sensors) {
    auto pit = m.sensor_patterns.find(s.name);
    const std::string pattern = pit == m.sensor_patterns.end() ? m.taxel_pattern : pit->second;
    std::vector<int> cols;
    const int n = s.reading_count();
    for (int k = 0; k < n; ++k) {
      const int r = s.layout.empty() ? k / s.cols : s.layout[k].first, c = s.layout.empty() ? k % s.cols : s.layout[k].second;
      std::string name = substitute(pattern, {{"sensor", s.name}, {"index", std::to_string(k)},
                                              {"row", std::to_string(r)}, {"col", std::to_string(c)}});
      int ci = find(name);
      if (ci < 0)
        throw DataError(where, "header has no column '" + name + "' for sensor '" + s.name + "' taxel " +
                                   std::to_string(k) + " (sensor is " + std::to_string(s.rows) + "x" +
                                   std::to_string(s.cols) + ", pattern '" + pattern + "')");
      cols.push_back(ci);
      used.insert(ci);
    }
    // One more taxel column than the sensor has means the data are of
    // another sensor size: refuse instead of silently dropping readings.
    if (pattern.find("{index}") != std::string::npos) {
      std::string beyond = substitute(pattern, {{"sensor", s.name}, {"index", std::to_string(n)}});
      if (find(beyond) >= 0)
        throw DataError(where, "header has taxel column '" + beyond + "' but sensor '" + s.name + "' has only " +
                                   std::to_string(n) + " taxels (" + std::to_string(s.rows) + "x" +
                                   std::to_string(s.cols) + ")");
    }
    L.taxels.push_back(std::move(cols));
  }
  for (const auto& jt : hand.joints) {
    auto jit = m.joint_columns.find(jt.name);
    std::string name = jit == m.joint_columns.end() ? substitute(m.joint_pattern, {{"joint", jt.name}}) : jit->second;
    int ci = find(name);
    if (ci < 0) throw DataError(where, "header has no column '" + name + "' for joint '" + jt.name + "'");
    L.joints.push_back(ci);
  }
  for (const auto& e : m.extra_columns) {
    int ci = find(e);
    if (ci < 0) throw DataError(where, "header has no extra column '" + e + "'");
    L.extra.emplace_back(e, ci);
  }
  return L;
}

double number_at(const std::vector<std::string>& f, int col, const std::vector<std::string>& header,
                 const std::string& where) {
  double v;
  if (!parse_finite(f[static_cast<std::size_t>(col)], &v)) {
    const std::string& text = f[static_cast<std::size_t>(col)];
    throw DataError(where, "column '" + header[static_cast<std::size_t>(col)] + "': '" + text + "' is not a finite number");
  }
  return v;
}

Label label_at(const std::vector<std::string>& f, int col, const std::string& where) {
  if (col < 0) return Label::Unlabelled;
  auto l = parse_label(f[static_cast<std::size_t>(col)]);
  if (!l) throw DataError(where, "unknown label '" + f[static_cast<std::size_t>(col)] + "' (expected stable, unstable or unlabelled; 1, 0 or -1)");
  return *l;
}

void ingest_csv(const std::string& path, std::istream& in, const HandSpec& hand, const IngestMapping& m,
                InputFormat fmt, const std::string& default_session,
                const std::function<void(GraspSequence&&)>& sink) {
  CsvReader csv(in, path, m.delimiter);
  std::vector<std::string> header, f;
  if (!csv.next(header)) throw DataError(path + ":1", "empty file, expected a header row");
  // A UTF-8 byte-order mark from spreadsheet exports.
  if (!header.empty() && header[0].rfind("\xEF\xBB\xBF", 0) == 0) header[0] = header[0].substr(3);
  const CsvLayout L = layout_from_header(header, hand, m, fmt, csv.where());

  GraspSequence cur = GraspSequence::for_hand(hand);
  bool open = false;
  std::size_t start_line = 0;
  std::set<std::string> seen;
  std::vector<float> jbuf(hand.joints.size());
  auto finish = [&] {
    if (!open) return;
    cur.validate(hand, path + ":" + std::to_string(start_line) + " (sequence '" + cur.id + "')");
    sink(std::move(cur));
    cur = GraspSequence::for_hand(hand);
    open = false;
  };
  auto str_at = [&](int c, const std::string& fallback) {
    return c < 0 ? fallback : f[static_cast<std::size_t>(c)];
  };
  while (csv.next(f)) {
    const std::string where = csv.where();
    if (f.size() != L.width)
      throw DataError(where, "expected " + std::to_string(L.width) + " columns as in the header, got " +
                                 std::to_string(f.size()));
    std::string id = fmt == InputFormat::CsvLong || L.sequence >= 0 ? str_at(L.sequence, "") : "";
    if (fmt == InputFormat::CsvWide && id.empty()) id = "row" + std::to_string(csv.line());
    if (id.empty()) throw DataError(where, "empty sequence id in column '" + m.sequence_column + "'");
    const bool new_seq = fmt == InputFormat::CsvWide || !open || id != cur.id;
    if (new_seq) {
      finish();
      if (!seen.insert(id).second)
        throw DataError(where, fmt == InputFormat::CsvWide
                                   ? "sequence id '" + id + "' appears twice"
                                   : "rows of sequence '" + id + "' are not contiguous (it appeared before); sort the file by sequence");
      open = true;
      start_line = csv.line();
      cur.id = id;
      cur.label = label_at(f, L.label, where);
      cur.object = str_at(L.object, "");
      cur.object_class = str_at(L.object_class, cur.object);
      cur.strategy = str_at(L.strategy, "");
      cur.session = str_at(L.session, default_session);
      if (!L.pose.empty()) {
        double p[7];
        for (int k = 0; k < 7; ++k) p[k] = number_at(f, L.pose[static_cast<std::size_t>(k)], header, where);
        cur.pose = Pose{p[0], p[1], p[2], p[3], p[4], p[5], p[6]};
      }
      for (const auto& [name, c] : L.extra) {
        double v;
        if (parse_finite(f[static_cast<std::size_t>(c)], &v)) cur.extra[name] = v;
        else cur.extra[name] = f[static_cast<std::size_t>(c)];
      }
    } else if (L.label >= 0 && label_at(f, L.label, where) != cur.label) {
      throw DataError(where, "label of sequence '" + id + "' changes within the sequence (was " +
                                 label_name(cur.label) + ")");
    }
    double t = L.time >= 0 ? number_at(f, L.time, header, where) : 0.0;
    if (!cur.time.empty() && t < cur.time.back())
      throw DataError(where, "timestamp " + f[static_cast<std::size_t>(L.time)] + " goes backwards in sequence '" + id +
                                 "' (previous " + std::to_string(cur.time.back()) + ")");
    cur.time.push_back(t);
    for (std::size_t s = 0; s < hand.sensors.size(); ++s) {
      const auto& spec = hand.sensors[s];
      const std::size_t base = cur.tactile[s].size();
      cur.tactile[s].resize(base + static_cast<std::size_t>(spec.taxel_count()), 0.0f);
      for (std::size_t k = 0; k < L.taxels[s].size(); ++k) {
        const float v = static_cast<float>(number_at(f, L.taxels[s][k], header, where));
        const std::size_t cell = spec.layout.empty()
                                     ? k
                                     : static_cast<std::size_t>(spec.layout[k].first * spec.cols + spec.layout[k].second);
        cur.tactile[s][base + cell] = v;
      }
    }
    for (std::size_t j = 0; j < L.joints.size(); ++j)
      cur.joints.push_back(static_cast<float>(number_at(f, L.joints[j], header, where)));
  }
  finish();
}

// ------------------------------------------------------------------ JSON Lines

/// Append one sample given as {"time"|"t", "tactile": {sensor: [...]}, "joints": [...]|{...}}.
void push_json_sample(GraspSequence& g, const json& s, const HandSpec& hand, const std::string& where) {
  std::size_t taxels = 0;
  for (const auto& spec : hand.sensors) taxels += static_cast<std::size_t>(spec.taxel_count());
  std::vector<float> tac(taxels), joints(hand.joints.size());
  const double t = parse_json_sample(s, hand, where, tac.data(), joints.data());
  if (!g.time.empty() && t < g.time.back())
    throw DataError(where, "timestamp " + std::to_string(t) + " goes backwards in sequence '" + g.id + "' (previous " +
                               std::to_string(g.time.back()) + ")");
  g.time.push_back(t);
  std::size_t base = 0;
  for (std::size_t si = 0; si < hand.sensors.size(); ++si) {
    const auto n = static_cast<std::size_t>(hand.sensors[si].taxel_count());
    g.tactile[si].insert(g.tactile[si].end(), tac.begin() + static_cast<std::ptrdiff_t>(base),
                         tac.begin() + static_cast<std::ptrdiff_t>(base + n));
    base += n;
  }
  g.joints.insert(g.joints.end(), joints.begin(), joints.end());
}

void apply_json_metadata(GraspSequence& g, const json& j, const std::string& where, const std::string& default_session) {
  auto str = [&](const char* k, const std::string& fallback) {
    if (!j.contains(k)) return fallback;
    if (!j[k].is_string()) throw DataError(where, std::string("'") + k + "' must be a string");
    return j[k].get<std::string>();
  };
  g.object = str("object", g.object);
  g.object_class = str("object_class", g.object_class.empty() ? g.object : g.object_class);
  g.strategy = str("strategy", g.strategy);
  g.session = str("session", g.session.empty() ? default_session : g.session);
  if (j.contains("label")) {
    const json& l = j["label"];
    std::optional<Label> lab;
    if (l.is_string()) lab = parse_label(l.get<std::string>());
    else if (l.is_number_integer()) lab = parse_label(std::to_string(l.get<int>()));
    else if (l.is_boolean()) lab = l.get<bool>() ? Label::Stable : Label::Unstable;
    else if (l.is_null()) lab = Label::Unlabelled;
    if (!lab) throw DataError(where, "unknown label " + l.dump() + " (expected stable, unstable or unlabelled)");
    g.label = *lab;
  }
  if (j.contains("pose")) {
    const json& p = j["pose"];
    if (!p.is_array() || (p.size() != 7 && p.size() != 3))
      throw DataError(where, "'pose' must be [x, y, z] or [x, y, z, qw, qx, qy, qz]");
    double v[7] = {0, 0, 0, 1, 0, 0, 0};
    for (std::size_t k = 0; k < p.size(); ++k) {
      if (!p[k].is_number()) throw DataError(where, "'pose' must hold numbers");
      v[k] = p[k].get<double>();
    }
    g.pose = Pose{v[0], v[1], v[2], v[3], v[4], v[5], v[6]};
  }
  if (j.contains("extra")) {
    if (!j["extra"].is_object()) throw DataError(where, "'extra' must be an object");
    for (auto it = j["extra"].begin(); it != j["extra"].end(); ++it) g.extra[it.key()] = it.value();
  }
}

void ingest_jsonl(const std::string& path, std::istream& in, const HandSpec& hand, const std::string& default_session,
                  const std::function<void(GraspSequence&&)>& sink) {
  std::string line;
  std::size_t lineno = 0, start_line = 0;
  GraspSequence cur = GraspSequence::for_hand(hand);
  bool open = false;
  std::set<std::string> seen;
  auto finish = [&] {
    if (!open) return;
    cur.validate(hand, path + ":" + std::to_string(start_line) + " (sequence '" + cur.id + "')");
    sink(std::move(cur));
    cur = GraspSequence::for_hand(hand);
    open = false;
  };
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    const std::string where = path + ":" + std::to_string(lineno);
    json j = json::parse(line, nullptr, false);
    if (j.is_discarded()) throw DataError(where, "not valid JSON");
    if (!j.is_object()) throw DataError(where, "expected a JSON object per line");
    if (j.contains("samples")) {  // one whole sequence
      finish();
      std::string id = j.contains("id") && j["id"].is_string() ? j["id"].get<std::string>() : "";
      if (id.empty()) throw DataError(where, "sequence line has no string 'id'");
      if (!seen.insert(id).second) throw DataError(where, "sequence id '" + id + "' appears twice");
      cur.id = id;
      apply_json_metadata(cur, j, where, default_session);
      if (!j["samples"].is_array() || j["samples"].empty())
        throw DataError(where, "sequence '" + id + "' has no samples");
      for (std::size_t k = 0; k < j["samples"].size(); ++k)
        push_json_sample(cur, j["samples"][k], hand, where + " (sample " + std::to_string(k) + ")");
      open = true;
      start_line = lineno;
      finish();
      continue;
    }
    const json* idj = j.contains("sequence") ? &j["sequence"] : j.contains("id") ? &j["id"] : nullptr;
    if (!idj || !(idj->is_string() || idj->is_number_integer()))
      throw DataError(where, "sample line has no 'sequence' id (or use a sequence line with 'samples')");
    std::string id = idj->is_string() ? idj->get<std::string>() : std::to_string(idj->get<long long>());
    if (!open || id != cur.id) {
      finish();
      if (!seen.insert(id).second)
        throw DataError(where, "samples of sequence '" + id + "' are not contiguous (it appeared before)");
      cur.id = id;
      open = true;
      start_line = lineno;
    }
    apply_json_metadata(cur, j, where, default_session);
    push_json_sample(cur, j, hand, where);
  }
  finish();
}

/// Whether a seekable stream starts with the ROS bag magic; leaves it at the start.
bool has_bag_magic(std::istream& in) {
  char head[rosbag::kBagMagic.size()] = {};
  in.read(head, sizeof head);
  const bool bag = in.gcount() == static_cast<std::streamsize>(sizeof head) &&
                   std::string_view(head, sizeof head) == rosbag::kBagMagic;
  in.clear();
  in.seekg(0);
  return bag;
}

}  // namespace

void ingest_file(const std::string& path, const HandSpec& hand, const IngestMapping& mapping,
                 const std::string& default_session, const std::function<void(GraspSequence&&)>& sink) {
  check_mapping_names(mapping, hand, "mapping");
  std::ifstream file;
  std::istream* in = &std::cin;
  if (path != "-") {
    file.open(path, std::ios::binary);
    if (!file) throw IoError(path + ": cannot open: " + std::strerror(errno));
    in = &file;
  }
  InputFormat fmt;
  std::istringstream buffered;  // stdin that starts like a ROS bag, read whole to check the magic
  if (path == "-" && !mapping.format) {
    // stdin has no name to go by: JSON Lines start with '{', CSV with a header,
    // a ROS bag with its magic.
    int c;
    while ((c = in->peek()) != EOF && std::isspace(c)) in->get();
    if (in->peek() == '#') {
      buffered.str(std::string(std::istreambuf_iterator<char>(*in), std::istreambuf_iterator<char>()));
      in = &buffered;
    }
    fmt = in->peek() == '{' ? InputFormat::JsonLines
          : buffered.str().starts_with(rosbag::kBagMagic) ? InputFormat::RosBag : InputFormat::CsvLong;
  } else if (!mapping.format && path != "-" && has_bag_magic(file)) {
    fmt = InputFormat::RosBag;  // the magic decides whatever the file is called
  } else {
    fmt = detect_format(path, mapping);
  }
  ingest_stream(*in, path, fmt, hand, mapping, default_session, sink);
}

void ingest_stream(std::istream& in, const std::string& name, InputFormat fmt, const HandSpec& hand,
                   const IngestMapping& mapping, const std::string& default_session,
                   const std::function<void(GraspSequence&&)>& sink) {
  check_mapping_names(mapping, hand, "mapping");
  if (fmt == InputFormat::RosBag) {
    if (!mapping.rosbag)
      throw UsageError(name + ": a ROS bag needs a mapping with a \"rosbag\" section naming its topics "
                              "(--mapping configs/ingest/rosbag_sdh.json; docs/rosbag.md)");
    rosbag::ingest_rosbag(in, name, hand, *mapping.rosbag, default_session, sink);
  } else if (fmt == InputFormat::JsonLines) ingest_jsonl(name, in, hand, default_session, sink);
  else ingest_csv(name, in, hand, mapping, fmt, default_session, sink);
  if (in.bad()) throw IoError(name + ": read error");
}

}  // namespace graspml::data

#include "graspml/features/extract_file.hpp"

#include <algorithm>

#include "graspml/data/grasp_store.hpp"
#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"
#include "graspml/util/progress.hpp"

namespace graspml::features {

FeatureTable extract_file(const std::string& path, const ExtractSpec& spec, const ExtractFileOptions& opt) {
  data::GraspFileReader reader(path);
  const data::HandSpec& hand = reader.hand();
  spec.validate(hand);  // refuse before reading samples
  const std::size_t S = reader.sequence_count();
  const std::size_t block = std::max<std::size_t>(1, opt.block_sequences);

  FeatureTable out;
  out.hand = hand;
  out.spec = spec.to_json();
  out.feature_names = spec.feature_names(hand);
  for (const char* g : {"object", "object_class", "strategy", "session"}) out.groups[g];
  std::vector<FeatureTable> parts;
  util::Progress progress("extract", S, false);
  std::size_t rows = 0;
  for (std::size_t first = 0; first < S; first += block) {
    const std::size_t n = std::min(block, S - first);
    std::vector<data::GraspSequence> seqs;
    if (spec.samples.mode == SampleMode::Last && n > 0) {
      // Single-shot features need only x_T: read one sample per sequence.
      seqs.reserve(n);
      for (std::size_t i = first; i < first + n; ++i) {
        const auto& info = reader.sequences()[i];
        if (info.length < 1) throw DataError(path + ":/sequences/length", "sequence '" + info.id + "' has no samples");
        const auto L = static_cast<std::size_t>(info.length);
        const auto m = static_cast<std::size_t>(spec.compensation.contact.max_samples);
        if (!spec.compensation.baseline) {
          seqs.push_back(reader.read_samples(i, L - 1, 1));
        } else if (L <= m + 1) {
          seqs.push_back(reader.read_sequence(i));  // the baseline needs the first samples too
        } else {
          // First max_samples samples (all the baseline can use) + x_T, which is
          // then the last sample as before.
          data::GraspSequence q = reader.read_samples(i, 0, m);
          const data::GraspSequence last = reader.read_samples(i, L - 1, 1);
          std::vector<std::span<const float>> fr;
          for (const auto& f : last.tactile) fr.emplace_back(f);
          q.push_sample(last.time[0], fr, last.joints);
          seqs.push_back(std::move(q));
        }
      }
    } else {
      seqs = reader.read_sequences(first, n);
    }
    FeatureTable part = extract_features(hand, seqs, spec, opt.threads, static_cast<std::int64_t>(first));
    if (spec.samples.mode == SampleMode::Last)
      for (std::size_t r = 0; r < part.rows(); ++r)
        part.time_index[r] = static_cast<std::int32_t>(reader.sequences()[static_cast<std::size_t>(part.sequence[r])].length - 1);
    rows += part.rows();
    parts.push_back(std::move(part));
    if (opt.progress) progress.advance(n);
  }
  progress.finish();
  out.X.resize(static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(out.feature_names.size()));
  Eigen::Index r0 = 0;
  for (auto& p : parts) {
    if (p.rows()) out.X.middleRows(r0, static_cast<Eigen::Index>(p.rows())) = p.X;
    r0 += static_cast<Eigen::Index>(p.rows());
    out.label.insert(out.label.end(), p.label.begin(), p.label.end());
    out.sequence.insert(out.sequence.end(), p.sequence.begin(), p.sequence.end());
    out.sequence_id.insert(out.sequence_id.end(), p.sequence_id.begin(), p.sequence_id.end());
    out.time_index.insert(out.time_index.end(), p.time_index.begin(), p.time_index.end());
    for (auto& [g, v] : p.groups) out.groups[g].insert(out.groups[g].end(), v.begin(), v.end());
    p = FeatureTable{};
  }
  return out;
}

nlohmann::json load_spec(const std::string& path) {
  // HDF5 files start with the signature \x89HDF.
  std::string head;
  {
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) throw IoError("cannot open spec '" + path + "'");
    char buf[8] = {0};
    const std::size_t got = std::fread(buf, 1, 8, f);
    std::fclose(f);
    head.assign(buf, got);
  }
  // The spec only: describe_feature_file does not load X.
  if (head.size() >= 4 && head.compare(0, 4, "\x89HDF") == 0) return describe_feature_file(path)["spec"];
  return util::load_json_file(path);
}

}  // namespace graspml::features

#include "graspml/learn/model_bundle.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "graspml/learn/blob.hpp"
#include "graspml/learn/svm.hpp"
#include "graspml/util/atomic_file.hpp"
#include "graspml/util/error.hpp"

namespace graspml::learn {

// ---------------------------------------------------------------- Pipeline

Pipeline::Pipeline(std::vector<std::string> names, nlohmann::json spec, std::string type, nlohmann::json params)
    : names_(std::move(names)), spec_(std::move(spec)), inner_type_(std::move(type)), inner_params_(std::move(params)) {
  clf_ = make_classifier(inner_type_, inner_params_);  // validates parameters now (UsageError before any work)
  inner_params_ = clf_->params();
}

Pipeline::Pipeline(Preprocessor pre, std::unique_ptr<Classifier> clf)
    : pre_(std::move(pre)), clf_(std::move(clf)) {
  inner_type_ = clf_->type();
  inner_params_ = clf_->params();
  names_ = {};
  dims_ = pre_.input_dim();
}

void Pipeline::fit_impl(const Matrix& X, const std::vector<int>& y, const FitOptions& opt) {
  pre_.fit(X, names_, spec_);
  const Matrix Z = pre_.transform(X);
  clf_ = make_classifier(inner_type_, inner_params_);
  clf_->fit(Z, y, opt);
}

namespace {
/// `use(z)` on the preprocessed row z of x, on the stack for the usual
/// widths (no allocation per sample on the stream's hot path).
template <class Use>
auto with_transformed_row(const Preprocessor& pre, const float* x, Use use) {
  float buf[256];
  std::vector<float> big;
  float* z = buf;
  if (pre.output_dim() > 256) {
    big.resize(pre.output_dim());
    z = big.data();
  }
  pre.transform_row(x, z);
  return use(z);
}
}  // namespace

double Pipeline::probability(const float* x) const {
  return with_transformed_row(pre_, x, [&](const float* z) { return clf_->probability(z); });
}

int Pipeline::predict(const float* x) const {
  return with_transformed_row(pre_, x, [&](const float* z) { return clf_->predict(z); });
}

nlohmann::json Pipeline::save_state() const { return clf_->save_state(); }
void Pipeline::load_state(const nlohmann::json& state) { clf_->load_state(state); }

// ---------------------------------------------------------------- checks

void ModelBundle::check_hand(const data::HandSpec& data_hand, const std::string& where) const {
  std::string diff;
  if (!hand.compatible_with(data_hand, &diff))
    throw DataError(where, "data are from hand '" + data_hand.name + "' but the model was trained for hand '" +
                               hand.name + "': " + diff);
}

void ModelBundle::check_columns(const std::vector<std::string>& names, const std::string& where) const {
  if (names == feature_names) return;
  std::string what = "feature columns differ from the model's: data have " + std::to_string(names.size()) +
                     " columns, the model expects " + std::to_string(feature_names.size());
  const std::size_t n = std::min(names.size(), feature_names.size());
  for (std::size_t i = 0; i < n; ++i)
    if (names[i] != feature_names[i]) {
      what += "; first difference at column " + std::to_string(i) + ": '" + names[i] + "' vs model '" +
              feature_names[i] + "'";
      break;
    }
  throw DataError(where, what + " (extract the data with the model's spec, e.g. predict on grasps.h5)");
}

// ---------------------------------------------------------------- save / load

void save_model_bundle(const ModelBundle& b, const std::string& path) {
  if (!b.model || !b.model->fitted()) throw Error("cannot save an unfitted model");
  // Members written in a fixed order with the format name first (see header).
  std::string text = "{\"format\": \"" + std::string(kModelFormatName) +
                     "\", \"format_version\": " + std::to_string(kModelFormatVersion) + ",\n";
  auto member = [&](const char* key, const nlohmann::json& v, bool last = false) {
    text += "\"" + std::string(key) + "\": " + v.dump() + (last ? "\n" : ",\n");
  };
  member("hand", b.hand.to_json());
  member("extraction", b.extraction);
  member("feature_names", b.feature_names);
  member("preprocess", b.model->preprocessor().to_json());
  member("classifier", save_classifier(b.model->classifier()));
  member("training", b.training);
  member("provenance", b.provenance, true);
  text += "}\n";
  util::write_text_atomic(path, text);
}

ModelBundle load_model_bundle(const std::string& path) {
  const std::string text = util::read_text(path);
  if (text.empty()) throw DataError(path, "empty file (expected a grasp-ml model bundle)");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    const bool at_end = e.byte + 1 >= text.size();
    throw FormatError(path, std::string(at_end ? "truncated model bundle: the file ends at byte " : "corrupt model bundle at byte ") +
                                std::to_string(e.byte) + " of " + std::to_string(text.size()) +
                                (at_end ? " before the JSON document is complete" : ""));
  } catch (const nlohmann::json::exception& e) {
    // e.g. a number that overflows a double (out_of_range from the parser)
    throw FormatError(path, std::string("corrupt model bundle (") + e.what() + ")");
  }
  if (!j.is_object() || !j.contains("format"))
    throw FormatError(path, "not a grasp-ml model bundle (no \"format\" member)");
  if (j["format"] != kModelFormatName)
    throw FormatError(path, "not a grasp-ml model bundle: format is " + j["format"].dump() + ", expected \"" +
                                kModelFormatName + "\"");
  const auto& v = require(j, "format_version", path);
  if (!v.is_number_integer()) throw FormatError(path, "format_version must be an integer, found " + v.dump());
  if (v.get<long long>() != kModelFormatVersion)
    throw FormatError(path, "unknown model bundle format_version " + v.dump() + " (this grasp-ml reads version " +
                                std::to_string(kModelFormatVersion) +
                                (v.get<long long>() > kModelFormatVersion ? "; the file is from a newer grasp-ml)" : ")"));
  ModelBundle b;
  try {
    b.hand = data::HandSpec::from_json(require(j, "hand", path), path + ": hand");
    b.extraction = require(j, "extraction", path);
    b.feature_names = require(j, "feature_names", path).get<std::vector<std::string>>();
    auto pre = Preprocessor::from_json(require(j, "preprocess", path), path + ": preprocess");
    auto clf = load_classifier(require(j, "classifier", path), path + ": classifier");
    if (pre.input_dim() != static_cast<int>(b.feature_names.size()) || pre.output_dim() != clf->dims())
      throw FormatError(path, "preprocessing (" + std::to_string(pre.input_dim()) + " -> " +
                                  std::to_string(pre.output_dim()) + " columns) disagrees with " +
                                  std::to_string(b.feature_names.size()) + " feature names or the classifier's " +
                                  std::to_string(clf->dims()) + " inputs");
    b.model = std::make_unique<Pipeline>(std::move(pre), std::move(clf));
    b.training = j.value("training", nlohmann::json::object());
    b.provenance = j.value("provenance", nlohmann::json::object());
  } catch (const FormatError&) {
    throw;
  } catch (const DataError& e) {
    throw FormatError(path, e.what());
  } catch (const nlohmann::json::exception& e) {
    throw FormatError(path, std::string("malformed model bundle: ") + e.what());
  }
  return b;
}

nlohmann::json describe_model_file(const std::string& path) {
  const ModelBundle b = load_model_bundle(path);
  nlohmann::json d;
  d["kind"] = "model";
  d["format"] = kModelFormatName;
  d["format_version"] = kModelFormatVersion;
  d["path"] = path;
  std::error_code ec;
  if (path != "-") d["file_bytes"] = std::filesystem::file_size(path, ec);
  d["hand"] = b.hand.name;
  d["classifier"] = {{"type", b.model->type()}, {"params", b.model->params()}};
  if (auto* s = dynamic_cast<const SvmClassifier*>(&b.model->classifier()))
    d["classifier"]["support_vectors"] = s->support_vector_count();
  d["feature_count"] = b.feature_names.size();
  d["classifier_inputs"] = b.model->preprocessor().output_dim();
  d["pca_components"] = b.model->preprocessor().pca() ? b.model->preprocessor().pca()->output_dim() : 0;
  d["extraction"] = b.extraction;
  d["training"] = b.training;
  d["provenance"] = b.provenance;
  return d;
}

// ---------------------------------------------------------------- export

void export_libsvm(const ModelBundle& b, const std::string& model_path, const std::string& scale_path) {
  const auto* svm = dynamic_cast<const SvmClassifier*>(&b.model->classifier());
  if (!svm) throw UsageError("--format libsvm needs an SVM model; this bundle holds a " + b.model->type() + " classifier");
  const nlohmann::json pj = b.model->preprocessor().to_json();
  if (!pj["pca"].is_null())
    throw UsageError("--format libsvm cannot express the bundle's PCA stage (svm-scale is per-column affine); use --format json");
  // svm-scale with lower = -1, upper = 1 maps x to -1 + 2 (x - lo) / (hi - lo);
  // lo = a - b, hi = a + b gives (x - a) / b, our stages' affine map.
  const auto pass = pj["pass"].get<std::vector<int>>();
  const auto methods = pj["methods"].get<std::vector<std::string>>();
  std::vector<double> a(pass.size(), 0.0), s(pass.size(), 1.0);
  std::size_t is = 0, im = 0;
  for (std::size_t i = 0; i < pass.size(); ++i) {
    if (pass[i] != static_cast<int>(i)) throw UsageError("--format libsvm: columns are reordered; use --format json");
    if (methods[i] == "standardize") {
      a[i] = pj["standardizer"]["mean"][is].get<double>();
      s[i] = pj["standardizer"]["scale"][is].get<double>();
      ++is;
    } else if (methods[i] == "minmax") {
      a[i] = pj["minmax"]["min"][im].get<double>();
      s[i] = pj["minmax"]["range"][im].get<double>();
      ++im;
    }
  }
  std::string scale = "x\n-1 1\n";
  char buf[128];
  for (std::size_t i = 0; i < pass.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%zu %.17g %.17g\n", i + 1, a[i] - s[i], a[i] + s[i]);
    scale += buf;
  }
  util::AtomicOutput out(model_path);
  svm->write_libsvm_model(out.temp_path());
  util::write_text_atomic(scale_path, scale);
  out.commit();
}

namespace {
nlohmann::json decode_blobs(const nlohmann::json& j) {
  if (j.is_object() && j.contains("dtype") && j.contains("base64") && j.contains("shape")) {
    nlohmann::json flat;
    const std::string dt = j["dtype"];
    if (dt == "f4") flat = unblob_f32(j, "blob");
    else if (dt == "f8") flat = unblob_f64(j, "blob");
    else flat = unblob_i32(j, "blob");
    return {{"shape", j["shape"]}, {"values", flat}};
  }
  if (j.is_object()) {
    nlohmann::json o = nlohmann::json::object();
    for (auto it = j.begin(); it != j.end(); ++it) o[it.key()] = decode_blobs(it.value());
    return o;
  }
  if (j.is_array()) {
    nlohmann::json a = nlohmann::json::array();
    for (const auto& v : j) a.push_back(decode_blobs(v));
    return a;
  }
  return j;
}
}  // namespace

nlohmann::json export_json(const ModelBundle& b) {
  return {{"format", kModelFormatName},
          {"format_version", kModelFormatVersion},
          {"hand", b.hand.to_json()},
          {"extraction", b.extraction},
          {"feature_names", b.feature_names},
          {"preprocess", b.model->preprocessor().to_json()},
          {"classifier", decode_blobs(save_classifier(b.model->classifier()))},
          {"training", b.training},
          {"provenance", b.provenance}};
}

}  // namespace graspml::learn

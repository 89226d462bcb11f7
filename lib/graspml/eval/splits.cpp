#include "graspml/eval/splits.hpp"

#include <algorithm>
#include <set>

#include "graspml/util/error.hpp"
#include "graspml/util/rng.hpp"

namespace graspml::eval {

namespace {
std::vector<std::size_t> of_class(const std::vector<int>& y, const std::vector<std::size_t>& rows, int cls) {
  std::vector<std::size_t> out;
  for (std::size_t r : rows)
    if (y[r] == cls) out.push_back(r);
  return out;
}
const char* class_word(int c) { return c ? "stable" : "unstable"; }
}  // namespace

std::vector<std::size_t> balance_subsample(const std::vector<int>& y, const std::vector<std::size_t>& rows,
                                           std::uint64_t seed) {
  std::vector<std::size_t> cls[2] = {of_class(y, rows, 0), of_class(y, rows, 1)};
  const int big = cls[0].size() > cls[1].size() ? 0 : 1;
  util::Rng rng(seed);
  rng.shuffle(cls[big]);
  cls[big].resize(cls[1 - big].size());
  std::vector<std::size_t> out(cls[0]);
  out.insert(out.end(), cls[1].begin(), cls[1].end());
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<std::size_t> balanced_sample(const std::vector<int>& y, const std::vector<std::size_t>& rows,
                                         std::size_t total, std::uint64_t seed, const std::string& where) {
  if (total < 2 || total % 2 != 0)
    throw UsageError("a balanced sample needs an even size >= 2, got " + std::to_string(total));
  std::vector<std::size_t> out;
  util::Rng rng(seed);
  for (int c : {0, 1}) {
    std::vector<std::size_t> v = of_class(y, rows, c);
    if (v.size() < total / 2)
      throw DataError(where, "a balanced sample of " + std::to_string(total) + " needs " + std::to_string(total / 2) +
                                 " " + class_word(c) + " samples, found " + std::to_string(v.size()));
    rng.shuffle(v);
    out.insert(out.end(), v.begin(), v.begin() + static_cast<std::ptrdiff_t>(total / 2));
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<int> stratified_kfold(const std::vector<int>& y, const std::vector<std::size_t>& rows, int k,
                                  std::uint64_t seed, const std::string& where) {
  if (k < 2) throw UsageError("cross-validation needs at least 2 folds, got " + std::to_string(k));
  // Name the scarcer class (and suggest a fold count it allows) before any
  // shuffling, so the message holds whichever class is short.
  std::size_t count[2] = {0, 0};
  for (std::size_t r : rows)
    if (y[r] == 0 || y[r] == 1) ++count[y[r]];
  const int scarce = count[1] < count[0] ? 1 : 0;
  if (count[scarce] < static_cast<std::size_t>(k))
    throw DataError(where, std::to_string(k) + "-fold cross-validation needs at least " + std::to_string(k) + " " +
                               class_word(scarce) + " samples, found " + std::to_string(count[scarce]) +
                               " (after balancing; " + std::to_string(count[1 - scarce]) + " " +
                               class_word(1 - scarce) + "); use --folds " +
                               std::to_string(std::max<std::size_t>(count[scarce], 2)) + " or fewer, or more data");
  std::vector<int> fold(rows.size(), 0);
  util::Rng rng(seed);
  int next = 0;
  for (int cls : {0, 1}) {
    std::vector<std::size_t> pos;  // positions into rows
    for (std::size_t i = 0; i < rows.size(); ++i)
      if (y[rows[i]] == cls) pos.push_back(i);
    rng.shuffle(pos);
    for (std::size_t i : pos) {
      fold[i] = next;
      next = (next + 1) % k;
    }
  }
  return fold;
}

std::vector<Split> folds_to_splits(const std::vector<std::size_t>& rows, const std::vector<int>& fold_of, int k) {
  std::vector<Split> s(static_cast<std::size_t>(k));
  for (std::size_t i = 0; i < rows.size(); ++i)
    for (int f = 0; f < k; ++f) (fold_of[i] == f ? s[f].test : s[f].train).push_back(rows[i]);
  for (auto& x : s) {
    std::sort(x.train.begin(), x.train.end());
    std::sort(x.test.begin(), x.test.end());
  }
  return s;
}

std::vector<std::string> group_values(const std::vector<std::string>& column, const std::vector<std::size_t>& rows) {
  std::set<std::string> s;
  for (std::size_t r : rows) s.insert(column[r]);
  return {s.begin(), s.end()};
}

std::vector<std::size_t> rows_where(const std::vector<std::string>& column, const std::vector<std::size_t>& rows,
                                    const std::string& value, bool equal) {
  std::vector<std::size_t> out;
  for (std::size_t r : rows)
    if ((column[r] == value) == equal) out.push_back(r);
  return out;
}

}  // namespace graspml::eval

#pragma once

// Test support: seeded mutations of a valid JSON document, for the tests that
// check a reader refuses every malformed input with its own typed error (and
// never with a JSON library exception, which a service would turn into a 500).

#include <gtest/gtest.h>

#include <cstddef>
#include <cstdio>
#include <random>
#include <string>
#include <typeinfo>
#include <vector>

#include <nlohmann/json.hpp>

namespace pbd::test {

/// Mutations of one valid document. Each call of next() returns the text of
/// one mutation, cycling through four kinds: a node replaced by a value of
/// another type or size (null, strings, numbers at the double range's ends,
/// 2^32 + 1, booleans, arrays, objects), a node deleted from its parent, the
/// text cut short, one byte of the text replaced by a printable character.
class JsonMutations {
 public:
  /// @param good a document the reader accepts; @param seed the generator's seed.
  JsonMutations(nlohmann::json good, std::uint64_t seed)
      : good_(std::move(good)), text_(good_.dump()), rng_(seed) {
    collect(good_, nlohmann::json::json_pointer());
  }

  /// The next mutated document as JSON text (not always valid JSON).
  std::string next() {
    using nlohmann::json;
    const int kind = count_++ % 4;
    if (kind < 2 && nodes_.size() > 1) {
      json j = good_;
      const auto& at = nodes_[pick(1, nodes_.size() - 1)];
      if (kind == 0) {
        j[at] = replacements()[pick(0, replacements().size() - 1)];
      } else {
        json& parent = j[at.parent_pointer()];
        if (parent.is_object())
          parent.erase(at.back());
        else
          parent.erase(static_cast<std::size_t>(std::stoul(at.back())));
      }
      return j.dump();
    }
    if (kind == 2) return text_.substr(0, pick(0, text_.size() - 1));
    std::string t = text_;
    t[pick(0, t.size() - 1)] = static_cast<char>(std::uniform_int_distribution<int>(32, 126)(rng_));
    return t;
  }

 private:
  static const std::vector<nlohmann::json>& replacements() {
    static const std::vector<nlohmann::json> r = {nullptr,
                                                  "x",
                                                  "",
                                                  -1,
                                                  0,
                                                  3.5,
                                                  1e308,
                                                  -1e308,
                                                  4294967297LL,
                                                  true,
                                                  nlohmann::json::array(),
                                                  nlohmann::json::array({1, 2, 3}),
                                                  nlohmann::json::object(),
                                                  nlohmann::json{{"value", nullptr}}};
    return r;
  }
  std::size_t pick(std::size_t lo, std::size_t hi) {
    return std::uniform_int_distribution<std::size_t>(lo, hi)(rng_);
  }
  void collect(const nlohmann::json& j, const nlohmann::json::json_pointer& at) {
    nodes_.push_back(at);
    if (j.is_object())
      for (const auto& [key, value] : j.items()) collect(value, at / key);
    if (j.is_array())
      for (std::size_t i = 0; i < j.size(); ++i) collect(j[i], at / i);
  }

  nlohmann::json good_;
  std::string text_;
  std::mt19937_64 rng_;
  std::vector<nlohmann::json::json_pointer> nodes_;
  int count_ = 0;
};

/// What a reader made of a run of mutations.
struct MutationOutcome {
  int accepted = 0;  ///< read without an error
  int refused = 0;   ///< refused with the reader's own error type
};

/// Feeds `trials` mutations to `read(text)`. Counts those it reads and those
/// it refuses with an `Error`, which goes to `check(error, trial)` for the
/// test's own assertions; any other exception fails the test, naming the
/// trial and the input. Prints the counts.
template <class Error, class Read, class Check>
MutationOutcome read_mutations(JsonMutations& mutations, int trials, Read&& read, Check&& check) {
  MutationOutcome out;
  for (int trial = 0; trial < trials; ++trial) {
    const std::string input = mutations.next();
    try {
      read(input);
      ++out.accepted;
    } catch (const Error& e) {
      check(e, trial);
      ++out.refused;
    } catch (const std::exception& e) {
      ADD_FAILURE() << "trial " << trial << " threw " << typeid(e).name() << ": " << e.what()
                    << "\n"
                    << input;
    }
  }
  std::printf("%d mutations: %d read, %d refused\n", trials, out.accepted, out.refused);
  return out;
}

}  // namespace pbd::test

#include "auth.hpp"

#include <fstream>
#include <sstream>

#include "pbd/api/error.hpp"

namespace pbd::gateway {

namespace {

constexpr std::size_t kMinTokenLength = 16;
constexpr std::size_t kMaxTokenLength = 256;

bool equal_constant_time(std::string_view a, std::string_view b) {
  // Length differences are not secret (tokens have public length bounds);
  // the bytes are.
  if (a.size() != b.size()) return false;
  unsigned char diff = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    diff |= static_cast<unsigned char>(a[i]) ^ static_cast<unsigned char>(b[i]);
  }
  return diff == 0;
}

std::string trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string_view::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return std::string(s.substr(b, e - b + 1));
}

}  // namespace

std::string_view scope_name(Scope s) noexcept {
  switch (s) {
    case kScopeRead:
      return "read";
    case kScopeSubmit:
      return "submit";
  }
  return "?";
}

TokenSet TokenSet::disabled() {
  TokenSet t;
  t.enabled_ = false;
  return t;
}

TokenSet TokenSet::from_file(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) {
    throw api::InputError("gateway.token_file", file.string(), "cannot read the token file");
  }
  std::stringstream ss;
  ss << in.rdbuf();
  return parse(ss.str(), file.string());
}

TokenSet TokenSet::parse(std::string_view text, const std::string& where) {
  TokenSet set;
  std::istringstream lines{std::string(text)};
  std::string raw;
  int n = 0;
  while (std::getline(lines, raw)) {
    ++n;
    const std::string at = where + ":" + std::to_string(n);
    const auto hash = raw.find('#');
    const std::string line = trim(hash == std::string::npos ? raw : raw.substr(0, hash));
    if (line.empty()) continue;
    std::istringstream words(line);
    std::string token;
    std::string scopes;
    std::string extra;
    words >> token >> scopes >> extra;
    if (scopes.empty() || !extra.empty()) {
      throw api::InputError(at, line.substr(0, 8) + "...",
                            "expected '<token> <scope>[,<scope>...]'");
    }
    if (token.size() < kMinTokenLength || token.size() > kMaxTokenLength) {
      throw api::InputError(
          at, token.substr(0, 4) + "...",
          "a token must be 16 to 256 characters long (e.g. `openssl rand -hex 24`)");
    }
    for (const char c : token) {
      if (c < 0x21 || c > 0x7e)
        throw api::InputError(at, token.substr(0, 4) + "...", "a token must be printable ASCII");
    }
    Token t{token, 0};
    std::istringstream list(scopes);
    std::string scope;
    while (std::getline(list, scope, ',')) {
      if (scope == "read") {
        t.scopes |= kScopeRead;
      } else if (scope == "submit") {
        t.scopes |= kScopeSubmit;
      } else {
        throw api::InputError(at, scope, "unknown scope; known scopes: read, submit");
      }
    }
    for (const auto& other : set.tokens_) {
      if (other.value == t.value)
        throw api::InputError(at, token.substr(0, 4) + "...", "token listed twice");
    }
    set.tokens_.push_back(std::move(t));
  }
  return set;
}

AuthOutcome TokenSet::check(const std::optional<std::string>& authorization, Scope scope) const {
  if (!enabled_) return AuthOutcome::kOk;
  if (!authorization) return AuthOutcome::kMissing;
  const std::string_view h = *authorization;
  constexpr std::string_view kBearer = "Bearer ";
  if (h.size() <= kBearer.size() || h.substr(0, kBearer.size()) != kBearer)
    return AuthOutcome::kMissing;
  const std::string_view presented = h.substr(kBearer.size());
  const Token* found = nullptr;
  for (const auto& t : tokens_) {
    if (equal_constant_time(t.value, presented)) found = &t;
  }
  if (found == nullptr) return AuthOutcome::kInvalidToken;
  return (found->scopes & scope) != 0 ? AuthOutcome::kOk : AuthOutcome::kMissingScope;
}

}  // namespace pbd::gateway

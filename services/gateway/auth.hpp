#pragma once

// Bearer-token authentication of the gateway (RFC 6750): tokens and their
// scopes come from a token file (docs/gateway.md gives the format):
//
//   # comment
//   <token> <scope>[,<scope>...]
//
// one token a line, scopes `read` (GET of jobs, models, plans, scene) and
// `submit` (POST of demonstrations and tasks). A token is 16 to 256
// printable ASCII characters without spaces. No DDS or HTTP header here.

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace pbd::gateway {

/// Scopes a token may carry (bit set).
enum Scope : unsigned {
  kScopeRead = 1U << 0,    ///< "read": GET /v1/jobs, /v1/models, /v1/plans, /v1/scene
  kScopeSubmit = 1U << 1,  ///< "submit": POST /v1/demonstrations, /v1/tasks
};

/// Name of a scope as the token file and the API write it ("read", "submit").
[[nodiscard]] std::string_view scope_name(Scope s) noexcept;

/// Outcome of checking an Authorization header.
enum class AuthOutcome {
  kOk,            ///< known token with the scope
  kMissing,       ///< no Authorization header, or not "Bearer <token>" (HTTP 401)
  kInvalidToken,  ///< a bearer token that is not in the file (HTTP 401)
  kMissingScope,  ///< known token without the scope (HTTP 403)
};

/// The tokens of a token file, or "authentication off".
class TokenSet {
 public:
  /// Authentication off: every request is allowed (gateway.auth: off).
  static TokenSet disabled();
  /// Reads a token file. Throws api::InputError naming "gateway.token_file"
  /// (the file cannot be read) or "<file>:<line>" (a bad line: short token,
  /// unknown scope, duplicate token) with the value at fault.
  static TokenSet from_file(const std::filesystem::path& file);
  /// Parses token-file text; `where` names it in errors. Throws as from_file.
  static TokenSet parse(std::string_view text, const std::string& where);

  /// Checks an Authorization header value (nullopt: no header) for `scope`.
  /// Compares every known token in constant time per byte, so that the
  /// answer's timing does not tell how much of a guess was right.
  [[nodiscard]] AuthOutcome check(const std::optional<std::string>& authorization,
                                  Scope scope) const;
  /// False when authentication is off.
  [[nodiscard]] bool enabled() const noexcept { return enabled_; }
  /// Number of tokens loaded.
  [[nodiscard]] std::size_t size() const noexcept { return tokens_.size(); }

 private:
  struct Token {
    std::string value;
    unsigned scopes = 0;
  };
  bool enabled_ = true;
  std::vector<Token> tokens_;
};

}  // namespace pbd::gateway

#pragma once

#include <cstdlib>
#include <utility>
#include <variant>

namespace pbd::api {

/// Value-or-error for expected failures (timeouts, unreachable poses, missing
/// frames): the caller must look at it. `[[nodiscard]]` so that ignoring one
/// is a compiler warning (an error in pbd's build). Accessing the wrong
/// alternative aborts: that is a broken invariant in the caller, not input.
template <class T, class E>
class [[nodiscard]] Result {
 public:
  /// A success holding `value`.
  static Result ok(T value) { return Result(std::in_place_index<0>, std::move(value)); }
  /// A failure holding `error`.
  static Result fail(E error) { return Result(std::in_place_index<1>, std::move(error)); }

  /// True when this holds a value.
  [[nodiscard]] bool has_value() const noexcept { return v_.index() == 0; }
  explicit operator bool() const noexcept { return has_value(); }

  /// The value; aborts if this holds an error.
  [[nodiscard]] T& value() & { return get<0>(); }
  [[nodiscard]] const T& value() const& { return get<0>(); }
  [[nodiscard]] T&& value() && { return std::move(get<0>()); }
  /// The error; aborts if this holds a value.
  [[nodiscard]] const E& error() const& { return get<1>(); }

 private:
  template <std::size_t I, class... A>
  explicit Result(std::in_place_index_t<I> i, A&&... a) : v_(i, std::forward<A>(a)...) {}

  template <std::size_t I>
  auto& get() {
    if (v_.index() != I) std::abort();
    return std::get<I>(v_);
  }
  template <std::size_t I>
  const auto& get() const {
    if (v_.index() != I) std::abort();
    return std::get<I>(v_);
  }

  std::variant<T, E> v_;
};

}  // namespace pbd::api

#pragma once

// JSON codecs of the task, object and behaviour models (schemas in
// api/schemas/). Writers always emit every field. Readers check structure,
// types and values with api::JsonReader (json_reader.hpp) and throw
// api::InputError whose field() is the JSON path of the offending value,
// e.g. "actions[2].hand.value" (dotted keys, [i] for array elements,
// "(document)" for the document itself); the message repeats the path and
// says what was expected.

#include <string>

#include <nlohmann/json_fwd.hpp>

#include "pbd/api/behaviour_model.hpp"
#include "pbd/api/object_model.hpp"
#include "pbd/api/task_model.hpp"

namespace pbd::api {

[[nodiscard]] nlohmann::json to_json(const ObjectModel& m);
[[nodiscard]] nlohmann::json to_json(const HandAction& a);
[[nodiscard]] nlohmann::json to_json(const BehaviourModel& b);
[[nodiscard]] nlohmann::json to_json(const TaskModel& m);

/// Reads an object model; `path` prefixes the field names in errors.
[[nodiscard]] ObjectModel object_model_from_json(const nlohmann::json& j,
                                                 const std::string& path = "");
/// Reads a hand action. An unknown action symbol, hand or grasp name is an
/// InputError naming the field. Attribute priorities may be left out (Table 1 defaults).
[[nodiscard]] HandAction hand_action_from_json(const nlohmann::json& j,
                                               const std::string& path = "");
[[nodiscard]] BehaviourModel behaviour_model_from_json(const nlohmann::json& j,
                                                       const std::string& path = "");
/// Reads a task model and validates it (validate() below). A
/// schema_version newer than kTaskModelSchemaVersion is an InputError on
/// "schema_version"; older versions are migrated.
[[nodiscard]] TaskModel task_model_from_json(const nlohmann::json& j);
/// Parses text, then task_model_from_json; a JSON syntax error is an
/// InputError on "(document)" with the parser's position (parse_json()).
[[nodiscard]] TaskModel task_model_from_json_text(const std::string& text);

/// Checks what the types cannot: id syntax, finite numbers, start <= stop,
/// actions ordered by start, priorities in range, histogram sizes, every
/// object reference naming an object of the model (a missing object is an
/// error on the referring field), unique object ids, AP and step action
/// indices in range. Throws InputError naming the first bad field.
void validate(const TaskModel& m);

}  // namespace pbd::api

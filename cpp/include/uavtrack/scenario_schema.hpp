#pragma once
// The scenario schema: every parameter of a simulation defined once -- key, type, unit, group,
// description, and where it lives in SimulationParams. The default value is the member's
// default initialiser in the parameter structs; the valid range is checked by their validate()
// (whose Check names the scope and field that scenario_field_for_check() maps back to a key).
//
// Everything else derives from this table: the Python Scenario (its fields, defaults and
// documentation), the binding that turns a Python config into SimulationParams, the
// campaign's field types and the docs table (docs/scenario.md). To add a parameter: add the
// member with its default to its struct, its range check to validate(), and one line to the
// table in scenario_schema.cpp.

#include <array>
#include <cstddef>
#include <cstdint>

#include "uavtrack/simulation.hpp"

namespace uavtrack {

enum class FieldType : int {
  kScalar = 0,  ///< Scalar
  kVec3 = 1,    ///< Vec3
  kBool = 2,    ///< bool
  kChoice = 3,  ///< one of `choices` (an enum in C++)
  kPoints = 4,  ///< Points3 (N x 3, metres)
  kSeed = 5,    ///< std::uint64_t
  kCount = 6,   ///< int >= 0
};

inline constexpr std::size_t kMaxChoices = 8;

struct ScenarioField {
  const char* key;          ///< name in Python (Scenario field) and in configs
  FieldType type;
  const char* unit;         ///< SI unit, "px", "" for dimensionless
  const char* group;        ///< documentation group ("timing", "camera", ...)
  const char* description;  ///< one line
  const char* scope;        ///< Check::scope of the C++ member ("" at top level)
  const char* name;         ///< Check::field of the C++ member
  /// The member, for every type but kChoice (Scalar*, Vec3*, bool*, Points3*, uint64_t*, int*).
  void* (*member)(SimulationParams&);
  int (*get_choice)(const SimulationParams&);   ///< kChoice: index into choices
  void (*set_choice)(SimulationParams&, int);   ///< kChoice: set from an index
  std::array<const char*, kMaxChoices> choices; ///< kChoice: the names (nullptr-terminated)
};

/// The schema, in documentation order.
const ScenarioField* scenario_fields_begin() noexcept;
const ScenarioField* scenario_fields_end() noexcept;
std::size_t scenario_field_count() noexcept;

/// The field of a key, or nullptr.
const ScenarioField* find_scenario_field(const char* key) noexcept;

/// The field a failed Check refers to (by scope and field name without an index suffix such as
/// "[1]"), or nullptr.
const ScenarioField* scenario_field_for_check(const Check& check) noexcept;

/// The C++ defaults as a SimulationParams (the same as SimulationParams{}): what the schema's
/// defaults are read from.
inline SimulationParams default_simulation_params() noexcept { return SimulationParams{}; }

}  // namespace uavtrack

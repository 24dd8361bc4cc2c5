// The scenario schema and the output registry in Python: configs in, trajectories out.
#include "scenario_config.hpp"

#include <pybind11/stl.h>

#include <cstring>

#include "uavtrack/scenario_schema.hpp"

namespace uavtrack::bindings {
namespace {

std::string type_name(const py::handle& v) {
  return std::string(py::str(py::type::handle_of(v).attr("__name__")));
}

}  // namespace

double real_from(const py::handle& v, const std::string& key) {
  const bool complex = py::module_::import("numpy").attr("iscomplexobj")(v).cast<bool>();
  if (py::isinstance<py::bool_>(v) || complex || py::isinstance<py::str>(v) ||
      !(py::isinstance<py::float_>(v) || py::isinstance<py::int_>(v) || py::hasattr(v, "__float__"))) {
    throw py::type_error(key + " must be a real number, got " + type_name(v) + " " + std::string(py::repr(v)));
  }
  const double x = PyFloat_AsDouble(v.ptr());
  if (PyErr_Occurred()) {
    const bool overflow = PyErr_ExceptionMatches(PyExc_OverflowError);
    PyErr_Clear();
    if (overflow) throw py::value_error(key + " = " + std::string(py::repr(v)) + " does not fit a double");
    throw py::type_error(key + " must be a real number, got " + std::string(py::repr(v)));
  }
  return x;
}

namespace {

std::uint64_t as_uint64(const py::handle& v, const std::string& key, unsigned long long max) {
  if (!py::isinstance<py::int_>(v) || py::isinstance<py::bool_>(v)) {
    throw py::type_error(key + " must be a non-negative integer, got " + type_name(v) + " " +
                         std::string(py::repr(v)));
  }
  const unsigned long long x = PyLong_AsUnsignedLongLong(v.ptr());
  if (PyErr_Occurred() || x > max) {
    PyErr_Clear();
    // "2**64 - 1" reads better than 18446744073709551615.
    std::string upper = std::to_string(max);
    for (int bits = 1; bits <= 64; ++bits) {
      if (max == (bits == 64 ? ~0ULL : (1ULL << bits) - 1)) upper = "2**" + std::to_string(bits) + " - 1";
    }
    throw py::value_error(key + " must be an integer in [0, " + upper + "], got " + std::string(py::repr(v)));
  }
  return static_cast<std::uint64_t>(x);
}

void set_choice(const ScenarioField& f, SimulationParams& p, const py::handle& v) {
  std::string valid;
  for (int i = 0; i < static_cast<int>(kMaxChoices) && f.choices[static_cast<std::size_t>(i)] != nullptr; ++i) {
    const char* name = f.choices[static_cast<std::size_t>(i)];
    if (py::isinstance<py::str>(v) && v.cast<std::string>() == name) {
      f.set_choice(p, i);
      return;
    }
    valid += (valid.empty() ? "'" : ", '") + std::string(name) + "'";
  }
  throw py::value_error(std::string(f.key) + " must be one of " + valid + ", got " + std::string(py::repr(v)));
}

void set_field(const ScenarioField& f, SimulationParams& p, const py::handle& v) {
  const std::string key(f.key);
  switch (f.type) {
    case FieldType::kScalar:
      *static_cast<Scalar*>(f.member(p)) = static_cast<Scalar>(real_from(v, key));
      return;
    case FieldType::kVec3:
      *static_cast<Vec3*>(f.member(p)) = to_vec3(v, f.key);
      return;
    case FieldType::kBool:
      if (!py::isinstance<py::bool_>(v)) throw py::type_error(key + " must be a bool, got " + std::string(py::repr(v)));
      *static_cast<bool*>(f.member(p)) = v.cast<bool>();
      return;
    case FieldType::kChoice:
      set_choice(f, p, v);
      return;
    case FieldType::kPoints:
      *static_cast<Points3*>(f.member(p)) = to_points<Points3>(v, f.key);
      return;
    case FieldType::kSeed:
      *static_cast<std::uint64_t*>(f.member(p)) = as_uint64(v, key, ~0ULL);
      return;
    case FieldType::kCount:
      *static_cast<int*>(f.member(p)) = static_cast<int>(as_uint64(v, key, 1000000000ULL));
      return;
  }
}

py::object field_value(const ScenarioField& f, SimulationParams& p) {
  switch (f.type) {
    case FieldType::kScalar: return py::float_(static_cast<double>(*static_cast<Scalar*>(f.member(p))));
    case FieldType::kVec3: {
      const Vec3& v = *static_cast<Vec3*>(f.member(p));
      return py::make_tuple(static_cast<double>(v.x()), static_cast<double>(v.y()), static_cast<double>(v.z()));
    }
    case FieldType::kBool: return py::bool_(*static_cast<bool*>(f.member(p)));
    case FieldType::kChoice: return py::str(f.choices[static_cast<std::size_t>(f.get_choice(p))]);
    case FieldType::kPoints: {
      const Points3& pts = *static_cast<Points3*>(f.member(p));
      py::list rows;
      for (Eigen::Index r = 0; r < pts.rows(); ++r) {
        rows.append(py::make_tuple(static_cast<double>(pts(r, 0)), static_cast<double>(pts(r, 1)),
                                   static_cast<double>(pts(r, 2))));
      }
      return py::tuple(rows);
    }
    case FieldType::kSeed: return py::int_(*static_cast<std::uint64_t*>(f.member(p)));
    case FieldType::kCount: return py::int_(*static_cast<int*>(f.member(p)));
  }
  return py::none();
}

const char* type_label(FieldType t) {
  switch (t) {
    case FieldType::kScalar: return "float";
    case FieldType::kVec3: return "vec3";
    case FieldType::kBool: return "bool";
    case FieldType::kChoice: return "choice";
    case FieldType::kPoints: return "points";
    case FieldType::kSeed: return "seed";
    case FieldType::kCount: return "count";
  }
  return "unknown";
}

/// A NumPy array that owns (moves in) a std::vector.
template <typename T>
py::array_t<T> adopt(std::vector<T>&& data, std::vector<py::ssize_t> shape) {
  auto* owned = new std::vector<T>(std::move(data));
  py::capsule free_when_done(owned, [](void* ptr) { delete static_cast<std::vector<T>*>(ptr); });
  return py::array_t<T>(shape, owned->data(), free_when_done);
}

}  // namespace

SimulationParams params_from(const py::dict& config) {
  SimulationParams p;
  for (const auto& [key_obj, value] : config) {
    if (!py::isinstance<py::str>(key_obj)) {
      throw py::type_error("scenario keys must be strings, got " + std::string(py::repr(key_obj)));
    }
    const std::string key = key_obj.cast<std::string>();
    const ScenarioField* field = find_scenario_field(key.c_str());
    if (field == nullptr) throw py::value_error("unknown scenario field '" + key + "'");
    try {
      set_field(*field, p, value);
    } catch (const py::cast_error&) {
      throw py::type_error(key + " has a value of an unsupported type: " + std::string(py::repr(value)));
    }
  }
  const Check check = p.validate();
  if (!check.ok()) {
    const ScenarioField* f = scenario_field_for_check(check);
    const std::string field(check.field);
    const std::size_t bracket = field.find('[');
    const std::string key = f != nullptr ? std::string(f->key) + (bracket == std::string::npos ? "" : field.substr(bracket))
                                         : std::string(check.scope) + (check.scope[0] ? "." : "") + field;
    throw py::value_error(key + " must be " + check.requirement + ", got " + format_value(check.value));
  }
  return p;
}

OutputSet outputs_from(const py::object& names) {
  if (names.is_none()) return all_outputs();
  if (py::isinstance<py::str>(names)) throw py::type_error("outputs must be a sequence of output names, got a str");
  OutputSet set;
  for (const py::handle& item : names) {
    const std::string name = py::str(item);
    bool found = false;
    for (const OutputSpec& spec : output_specs()) {
      if (name == spec.name) {
        set.set(static_cast<std::size_t>(spec.id));
        found = true;
      }
    }
    if (!found) throw py::value_error("outputs: unknown output '" + name + "' (see uavtrack.OUTPUTS)");
  }
  return set;
}

std::uint64_t stream_from(const py::handle& value, const std::string& name) {
  return as_uint64(value, name, (1ULL << 60) - 1);
}

py::dict trajectory_to_python(Trajectory&& tr) {
  const auto T = static_cast<py::ssize_t>(tr.samples);
  const auto N = static_cast<py::ssize_t>(tr.feature_count);
  py::dict d;
  for (const OutputSpec& spec : output_specs()) {
    const auto i = static_cast<std::size_t>(spec.id);
    if (!tr.recorded.test(i)) continue;
    std::vector<py::ssize_t> shape{T};
    if (spec.width == 0) {
      shape = {T, N, 2};
    } else if (spec.width > 1) {
      shape = {T, spec.width};
    }
    if (spec.type == OutputType::kFloat64) {
      d[spec.name] = adopt(std::move(tr.f64[i]), shape);
    } else if (spec.type == OutputType::kUint8) {
      d[spec.name] = adopt(std::move(tr.u8[i]), shape);
    } else {
      d[spec.name] = adopt(std::move(tr.u8[i]), shape).attr("view")("bool");
    }
  }
  py::list events;
  for (const Event& e : tr.events) {
    py::dict ev;
    ev["t"] = e.t_s;
    ev["kind"] = event_kind_name(e.kind);
    events.append(ev);
  }
  d["events"] = events;
  d["desired_height"] = tr.desired_height_m;
  d["status"] = status_name(tr.status);
  std::string message = tr.status == Status::kOk ? std::string("ok")
                                                 : std::string(status_message(tr.status)) + " at t = " +
                                                       format_value(tr.end_time_s) + " s";
  if (tr.status == Status::kEndedTargetLost && tr.last_frame_status != Status::kOk) {
    message += "; last frame: " + std::string(status_message(tr.last_frame_status));
  }
  d["message"] = message;
  d["end_time"] = tr.end_time_s;
  return d;
}

void bind_scenario(py::module_& m) {
  m.def("scenario_schema", [] {
    SimulationParams defaults;
    py::list rows;
    for (const ScenarioField* f = scenario_fields_begin(); f != scenario_fields_end(); ++f) {
      py::dict row;
      row["key"] = f->key;
      row["type"] = type_label(f->type);
      row["unit"] = f->unit;
      row["group"] = f->group;
      row["description"] = f->description;
      row["default"] = field_value(*f, defaults);
      py::list choices;
      for (const char* c : f->choices) {
        if (c == nullptr) break;
        choices.append(c);
      }
      row["choices"] = py::tuple(choices);
      rows.append(row);
    }
    return rows;
  }, "The scenario schema: one dict per parameter (key, type, unit, group, description, default, choices).");

  m.def("scenario_fields", [] {
    std::vector<std::string> keys;
    for (const ScenarioField* f = scenario_fields_begin(); f != scenario_fields_end(); ++f) keys.emplace_back(f->key);
    return keys;
  }, "Names of the config keys simulate() accepts.");

  m.def("output_schema", [] {
    py::list rows;
    for (const OutputSpec& spec : output_specs()) {
      py::dict row;
      row["name"] = spec.name;
      row["unit"] = spec.unit;
      row["width"] = spec.width;
      row["components"] = spec.components;
      row["frame"] = spec.frame;
      row["dtype"] = spec.type == OutputType::kFloat64 ? "float64" : (spec.type == OutputType::kUint8 ? "uint8" : "bool");
      row["description"] = spec.description;
      rows.append(row);
    }
    return rows;
  }, "The recorded outputs: one dict per output (name, unit, width (0: per feature, (N, 2)), components, frame, dtype, description).");

  m.def("validate_config", [](const py::dict& config) { params_from(config); }, py::arg("config"),
        "Raise ValueError/TypeError naming the first bad field of a scenario config.");

  m.def("estimated_record_bytes", [](const py::dict& config) { return params_from(config).estimated_record_bytes(); },
        py::arg("config"), "Bytes a run's recording takes (every output).");
}

}  // namespace uavtrack::bindings

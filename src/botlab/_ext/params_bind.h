// Bindings generated from the field tables of core/include/botlab/params.h:
// each row becomes an attribute with its docstring and an entry of the
// class's `__fields__` metadata, from which botlab.core.params makes the
// Python dataclasses, the profile keys and the docs' key tables.
#pragma once

#include "bindings.h"

#include <cstring>
#include <new>

extern "C" {
#include "botlab/params.h"
}

namespace params_bind {

inline const char *bounds_name(botlab_bounds_t b)
{
    switch (b) {
    case BOTLAB_BOUNDS_FINITE: return "finite";
    case BOTLAB_BOUNDS_CLOSED: return "closed";
    case BOTLAB_BOUNDS_ABOVE: return "above";
    default: return "any";
    }
}

// A C type's name as Python will read it: "float", "int", "bool".
inline const char *python_type(const char *c_type)
{
    if (std::strcmp(c_type, "bool") == 0) {
        return "bool";
    }
    if (std::strcmp(c_type, "float") == 0 || std::strcmp(c_type, "double") == 0) {
        return "float";
    }
    return "int";
}

inline nb::dict number_field(const char *name, const char *c_type, double dflt, double lo, double hi,
                             botlab_bounds_t bounds, botlab_status_t status, const char *unit, const char *doc)
{
    nb::dict d;
    const char *type = python_type(c_type);
    d["name"] = name;
    d["kind"] = std::strcmp(type, "bool") == 0 ? "bool" : "number";
    d["c_type"] = c_type;
    d["type"] = type;
    if (std::strcmp(type, "float") == 0) {
        d["default"] = dflt;
    } else if (std::strcmp(type, "bool") == 0) {
        d["default"] = dflt != 0.0;
    } else {
        d["default"] = static_cast<long long>(dflt);
    }
    d["lo"] = lo;
    d["hi"] = hi;
    d["bounds"] = bounds_name(bounds);
    d["status"] = botlab_status_name(status);
    d["unit"] = unit;
    d["doc"] = doc;
    return d;
}

inline nb::dict typed_field(const char *name, const char *kind, nb::handle type, nb::object dflt, const char *doc)
{
    nb::dict d;
    d["name"] = name;
    d["kind"] = kind;
    d["type"] = type;
    d["default"] = dflt;
    d["unit"] = "";
    d["doc"] = doc;
    return d;
}

// A row's profile key (params.h, BOTLAB_PROFILE_KEY*), as __fields__'s
// "profile": key (a table or a path), default ("row", "required" or the value), the
// plausible range (bounds, lo, hi) and the key's own doc ("" = the row's).
inline nb::dict profile_key(const botlab_profile_key_t &key)
{
    nb::dict d;
    d["key"] = key.key;
    if (key.default_kind == BOTLAB_PROFILE_DEFAULT_VALUE) {
        d["default"] = key.default_value;
    } else {
        d["default"] = key.default_kind == BOTLAB_PROFILE_DEFAULT_REQUIRED ? "required" : "row";
    }
    d["bounds"] = bounds_name(key.bounds);
    d["lo"] = key.lo;
    d["hi"] = key.hi;
    d["doc"] = key.doc;
    return d;
}

// The row's metadata plus its profile key, for a row with the tail.
inline nb::dict with_profile(nb::dict d, const char *doc)
{
    (void)doc;
    d["profile"] = nb::none();
    return d;
}
inline nb::dict with_profile(nb::dict d, const char *doc, const botlab_profile_key_t &key)
{
    (void)doc;
    d["profile"] = profile_key(key);
    return d;
}

// A config class whose no-argument constructor gives the table's defaults.
template <typename T>
nb::class_<T> config_class(nb::module_ &m, const char *name, T (*defaults)(void), const char *doc)
{
    nb::class_<T> cls(m, name, doc);
    cls.def("__init__", [defaults](T *self) { new (self) T(defaults()); });
    return cls;
}

} // namespace params_bind

// An F or E row: its doc is the first of `...`, its profile key the second
// if the row has one (params.h).
#define BOTLAB_BIND_F(T_, name_, dflt_, lo_, hi_, bounds_, status_, unit_, ...)                       \
    cls_.def_rw(#name_, &Self_::name_, BOTLAB_ROW_DOC(__VA_ARGS__));                                \
    fields_.append(params_bind::with_profile(                                                        \
        params_bind::number_field(#name_, #T_, static_cast<double>(dflt_), static_cast<double>(lo_), \
                                  static_cast<double>(hi_), bounds_, status_, unit_,                 \
                                  BOTLAB_ROW_DOC(__VA_ARGS__)),                                      \
        __VA_ARGS__));
#define BOTLAB_BIND_E(T_, name_, dflt_, count_, ...)                                                 \
    cls_.def_rw(#name_, &Self_::name_, BOTLAB_ROW_DOC(__VA_ARGS__));                                \
    fields_.append(params_bind::with_profile(                                                        \
        params_bind::typed_field(#name_, "enum", nb::type<T_>(), nb::cast(static_cast<T_>(dflt_)),   \
                                 BOTLAB_ROW_DOC(__VA_ARGS__)),                                       \
        __VA_ARGS__));
#define BOTLAB_BIND_S(T_, name_, prefix_, doc_)                                                      \
    cls_.def_rw(#name_, &Self_::name_, doc_);                                                        \
    fields_.append(params_bind::typed_field(#name_, "struct", nb::type<T_>(), nb::none(), doc_));

// Binds every row of TABLE on the class `cls` (a nb::class_<T>) and sets its
// `__fields__`: nested struct and enum types must be bound before.
#define BOTLAB_BIND_FIELDS(cls, T, TABLE)                                                            \
    do {                                                                                             \
        auto &cls_ = (cls);                                                                          \
        using Self_ = T;                                                                             \
        nb::list fields_;                                                                            \
        TABLE(BOTLAB_BIND_F, BOTLAB_BIND_E, BOTLAB_BIND_S)                                           \
        cls_.attr("__fields__") = nb::tuple(fields_);                                                \
        cls_.attr("__c_type__") = #T;                                                                \
    } while (0)

// Binds an enum from its value table (BOTLAB_<ENUM>_VALUES).
#define BOTLAB_BIND_ENUM_VALUE(prefix_, name_, value_, doc_) .value(#name_, prefix_##name_, doc_)
#define BOTLAB_BIND_ENUM(m, T, pyname, doc, VALUES) nb::enum_<T>(m, pyname, doc) VALUES(BOTLAB_BIND_ENUM_VALUE)

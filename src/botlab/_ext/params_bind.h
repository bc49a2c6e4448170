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

// A config class whose no-argument constructor gives the table's defaults.
template <typename T>
nb::class_<T> config_class(nb::module_ &m, const char *name, T (*defaults)(void), const char *doc)
{
    nb::class_<T> cls(m, name, doc);
    cls.def("__init__", [defaults](T *self) { new (self) T(defaults()); });
    return cls;
}

} // namespace params_bind

#define BOTLAB_BIND_F(T_, name_, dflt_, lo_, hi_, bounds_, status_, unit_, doc_)                          \
    cls_.def_rw(#name_, &Self_::name_, doc_);                                                        \
    fields_.append(params_bind::number_field(#name_, #T_, static_cast<double>(dflt_),                \
                                             static_cast<double>(lo_), static_cast<double>(hi_),     \
                                             bounds_, status_, unit_, doc_));
#define BOTLAB_BIND_E(T_, name_, dflt_, count_, doc_)                                                \
    cls_.def_rw(#name_, &Self_::name_, doc_);                                                        \
    fields_.append(params_bind::typed_field(#name_, "enum", nb::type<T_>(),                          \
                                            nb::cast(static_cast<T_>(dflt_)), doc_));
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

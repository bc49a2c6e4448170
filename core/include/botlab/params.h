/* One declaration per parameter: the field tables of the config structs, and
 * the one shape of a validation error (docs/architecture.md, "Parameters").
 *
 * Each config struct of the core and of the sim is written once, as a field
 * table: an X-macro BOTLAB_<MODULE>_CONFIG_FIELDS(F, E, S) listing its rows
 * in declaration order.  Three kinds of row:
 *
 *   F(type, name, default, lo, hi, bounds, status, unit, doc[, profile key])
 *       a number or a flag; type is float, double, int8_t, int32_t, uint32_t
 *       or bool.
 *       bounds is what the generic check accepts:
 *         BOTLAB_BOUNDS_ANY     anything (not checked here: bools, or a rule
 *                               written by hand in the module's validate);
 *         BOTLAB_BOUNDS_FINITE  any finite value;
 *         BOTLAB_BOUNDS_CLOSED  finite and lo <= value <= hi;
 *         BOTLAB_BOUNDS_ABOVE   finite and lo <  value <= hi.
 *       A non-finite value is BOTLAB_ERR_NONFINITE, one out of bounds is
 *       `status`.  unit is the unit's spelling ("m", "rad/s", "" for none).
 *   E(type, name, default, count, doc[, profile key])
 *       an enum whose values are 0 .. count - 1 (else BOTLAB_ERR_MODE).
 *   S(type, name, prefix, doc)
 *       a nested config, checked by botlab_<prefix>_validate; its default is
 *       botlab_<prefix>_default_config().
 *
 * An F or E row that a robot profile sets (docs/profile.md) says so itself,
 * with one more argument after its doc, the key's declaration:
 *   BOTLAB_PROFILE_KEY(key, bounds, lo, hi, doc)
 *       the profile key `key` with the row's default; key is the profile's
 *       table ("control": the key control.<row name>) or, where the key's
 *       name is not the row's, its path ("control.odometry_integrator");
 *   BOTLAB_PROFILE_KEY_DEFAULT(key, value, bounds, lo, hi, doc)
 *       ... with the profile's own default (the MBot's 1 s command timeout);
 *   BOTLAB_PROFILE_KEY_REQUIRED(key, bounds, lo, hi, doc)
 *       ... that every profile must give.
 * bounds, lo, hi are the key's plausible range for an MBot-class robot, in
 * the row's terms (BOTLAB_BOUNDS_ANY: the row's own): a profile value
 * outside it is refused naming the range, though C would take it.  doc is
 * the key's meaning where the profile needs more than the row's doc ("":
 * the row's).  Only the Python binding reads the tail (`__fields__`'s
 * "profile"), from which botlab.core.keys makes the profile's keys: a new
 * profile-settable field is its row.  An expansion of F and E therefore
 * takes the doc and the tail as `...` (C11 wants one argument there at
 * least: the doc is always one); BOTLAB_ROW_DOC(__VA_ARGS__) is the doc.
 *
 * From that one table come the struct (BOTLAB_DECLARE_FIELDS), its defaults
 * (BOTLAB_DEFINE_DEFAULT), the per-field checks (BOTLAB_CHECK_FIELDS), and in
 * the Python extension the attributes, docstrings and the `__fields__`
 * metadata from which the Python dataclasses, the profile keys and the docs'
 * key tables are made.  Rules between fields (min <= max, a cutoff below
 * Nyquist) stay written by hand in the module's validate, after the table.
 *
 * Enums are tables too: BOTLAB_<ENUM>_VALUES(V) with rows
 * V(prefix, name, value, doc), declared by BOTLAB_DECLARE_ENUM_VALUE.
 *
 * Errors: every *_validate takes a caller-owned botlab_field_path_t (or
 * NULL) and writes the path of the refused field into it, nested to any
 * depth: "drive.left_calibration.forward.slope".  A nested validate writes
 * the inner path and the caller prefixes its own field name.  On success
 * the path is "".
 */
#ifndef BOTLAB_PARAMS_H
#define BOTLAB_PARAMS_H

#include <math.h>
#include <stdbool.h>
#include <stdint.h>

#include "botlab/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* isfinite for the core: for a float, a test of its exponent bits (IEEE-754
 * binary32: finite <=> the 8 exponent bits are not all ones), the library's
 * isfinite otherwise.  Why: without an FPU (the RP2040's Cortex-M0+) the
 * library's isfinite(float) is two soft-float calls (__aeabi_fcmpun and a
 * comparison against FLT_MAX), and the core checks the finiteness of nearly
 * every input of every step: at the board image's 220 Hz that was about a
 * tenth of its pass (docs/firmware.md, "Budget").  The bit test answers the
 * same for every float (core/tests/test_params.cpp compares the two on the
 * special values and on random bit patterns) on every target. */
static inline bool botlab_float_is_finite(float x)
{
    const union {
        float f;
        uint32_t u;
    } bits = {x};
    return (bits.u & 0x7F800000u) != 0x7F800000u;
}
static inline bool botlab_double_is_finite(double x)
{
    return isfinite(x);
}
#ifdef __cplusplus
#define botlab_isfinite(x) (std::isfinite(x))
#else
#define botlab_isfinite(x) _Generic((x), float: botlab_float_is_finite, default: botlab_double_is_finite)(x)
#endif

typedef enum {
    BOTLAB_BOUNDS_ANY = 0,
    BOTLAB_BOUNDS_FINITE = 1,
    BOTLAB_BOUNDS_CLOSED = 2,
    BOTLAB_BOUNDS_ABOVE = 3
} botlab_bounds_t;

/* Room for the deepest path of any config ("firmware.drive.gains.left_wheel
 * .integral_limit" is 45 characters); a longer path is cut, never overrun. */
#define BOTLAB_FIELD_PATH_CAPACITY 96

typedef struct {
    char path[BOTLAB_FIELD_PATH_CAPACITY];
} botlab_field_path_t;

/* Writes `name` (NULL: "") as the path and returns st; where may be NULL. */
botlab_status_t botlab_field_path_set(botlab_field_path_t *where, botlab_status_t st, const char *name);
/* Puts "name." in front of the path and returns st; where may be NULL.
 * For st == BOTLAB_OK the path is left as it is (""). */
botlab_status_t botlab_field_path_prefix(botlab_field_path_t *where, botlab_status_t st, const char *name);

/* The doc of a row, from an F or E expansion's `...` (doc[, profile key]). */
#define BOTLAB_ROW_DOC(...) BOTLAB_ROW_DOC_(__VA_ARGS__, 0)
#define BOTLAB_ROW_DOC_(doc, ...) doc

/* A profile key's declaration, a row's tail (above). */
typedef enum {
    BOTLAB_PROFILE_DEFAULT_ROW = 0,      /* the row's default */
    BOTLAB_PROFILE_DEFAULT_VALUE = 1,    /* default_value */
    BOTLAB_PROFILE_DEFAULT_REQUIRED = 2  /* none: the key must be given */
} botlab_profile_default_t;

typedef struct {
    const char *key;                     /* "control", or a path: "control.odometry_integrator" */
    botlab_profile_default_t default_kind;
    double default_value;                /* with BOTLAB_PROFILE_DEFAULT_VALUE */
    botlab_bounds_t bounds;              /* the plausible range; ANY: the row's */
    double lo, hi;
    const char *doc;                     /* the key's meaning; "": the row's doc */
} botlab_profile_key_t;

static inline botlab_profile_key_t botlab_profile_key_make(const char *key_path, botlab_profile_default_t kind,
                                                           double value, botlab_bounds_t bounds, double lo,
                                                           double hi, const char *doc)
{
    botlab_profile_key_t key;
    key.key = key_path;
    key.default_kind = kind;
    key.default_value = value;
    key.bounds = bounds;
    key.lo = lo;
    key.hi = hi;
    key.doc = doc;
    return key;
}

#define BOTLAB_PROFILE_KEY(key, bounds, lo, hi, doc) \
    botlab_profile_key_make(#key, BOTLAB_PROFILE_DEFAULT_ROW, 0.0, bounds, lo, hi, doc)
#define BOTLAB_PROFILE_KEY_DEFAULT(key, value, bounds, lo, hi, doc) \
    botlab_profile_key_make(#key, BOTLAB_PROFILE_DEFAULT_VALUE, value, bounds, lo, hi, doc)
#define BOTLAB_PROFILE_KEY_REQUIRED(key, bounds, lo, hi, doc) \
    botlab_profile_key_make(#key, BOTLAB_PROFILE_DEFAULT_REQUIRED, 0.0, bounds, lo, hi, doc)

/* pi rounded to float (3.14159274f, just above pi): the one spelling of pi
 * in the core, for table bounds (angles) and the code alike. */
#define BOTLAB_PI_F 3.14159265358979f

#define BOTLAB_INF_F INFINITY
#define BOTLAB_INF_D HUGE_VAL

/* The generic check of one F row, per C type: botlab_param_check_float,
 * _double (NONFINITE first), _int32_t, _uint32_t, _int8_t (no NaN). */
#define BOTLAB_PARAM_CHECK_REAL(T)                                                        \
    static inline botlab_status_t botlab_param_check_##T(T value, T lo, T hi,            \
                                                         botlab_bounds_t bounds,         \
                                                         botlab_status_t status)         \
    {                                                                                    \
        if (bounds == BOTLAB_BOUNDS_ANY) {                                               \
            return BOTLAB_OK;                                                            \
        }                                                                                \
        if (!botlab_isfinite(value)) {                                                          \
            return BOTLAB_ERR_NONFINITE;                                                 \
        }                                                                                \
        if (bounds == BOTLAB_BOUNDS_FINITE) {                                            \
            return BOTLAB_OK;                                                            \
        }                                                                                \
        const bool low_ok = (bounds == BOTLAB_BOUNDS_ABOVE) ? (value > lo) : (value >= lo); \
        return (low_ok && value <= hi) ? BOTLAB_OK : status;                             \
    }
#define BOTLAB_PARAM_CHECK_INTEGER(T)                                                     \
    static inline botlab_status_t botlab_param_check_##T(T value, T lo, T hi,            \
                                                         botlab_bounds_t bounds,         \
                                                         botlab_status_t status)         \
    {                                                                                    \
        if (bounds == BOTLAB_BOUNDS_ANY || bounds == BOTLAB_BOUNDS_FINITE) {             \
            return BOTLAB_OK;                                                            \
        }                                                                                \
        const bool low_ok = (bounds == BOTLAB_BOUNDS_ABOVE) ? (value > lo) : (value >= lo); \
        return (low_ok && value <= hi) ? BOTLAB_OK : status;                             \
    }
BOTLAB_PARAM_CHECK_REAL(float)
BOTLAB_PARAM_CHECK_REAL(double)
BOTLAB_PARAM_CHECK_INTEGER(int32_t)
BOTLAB_PARAM_CHECK_INTEGER(uint32_t)
/* int8_t: the polarities (+1 / -1), whose "not 0" rule is written by hand. */
BOTLAB_PARAM_CHECK_INTEGER(int8_t)

static inline botlab_status_t botlab_param_check_bool(bool value, bool lo, bool hi,
                                                      botlab_bounds_t bounds, botlab_status_t status)
{
    (void)value; (void)lo; (void)hi; (void)bounds; (void)status;
    return BOTLAB_OK;
}

/* --- expansions of a field table ----------------------------------------- */

#define BOTLAB_FIELD_DECLARE_F(type, name, dflt, lo, hi, bounds, status, unit, ...) type name;
#define BOTLAB_FIELD_DECLARE_E(type, name, dflt, count, ...) type name;
#define BOTLAB_FIELD_DECLARE_S(type, name, prefix, doc) type name;
/* The members of a struct: typedef struct { BOTLAB_DECLARE_FIELDS(T) } x_t; */
#define BOTLAB_DECLARE_FIELDS(TABLE) \
    TABLE(BOTLAB_FIELD_DECLARE_F, BOTLAB_FIELD_DECLARE_E, BOTLAB_FIELD_DECLARE_S)

/* C's {0} is C++'s {} (which -Wextra does not take for missing members). */
#ifdef __cplusplus
#define BOTLAB_ZERO_INIT {}
#else
#define BOTLAB_ZERO_INIT {0}
#endif
#define BOTLAB_FIELD_DEFAULT_F(type, name, dflt, lo, hi, bounds, status, unit, ...) cfg.name = (dflt);
#define BOTLAB_FIELD_DEFAULT_E(type, name, dflt, count, ...) cfg.name = (dflt);
#define BOTLAB_FIELD_DEFAULT_S(type, name, prefix, doc) cfg.name = botlab_##prefix##_default_config();
/* Defines `config_t botlab_<prefix>_default_config(void)` from the table. */
#define BOTLAB_DEFINE_DEFAULT(config_t, prefix, TABLE)                                   \
    config_t botlab_##prefix##_default_config(void)                                      \
    {                                                                                    \
        config_t cfg = BOTLAB_ZERO_INIT;                                                 \
        TABLE(BOTLAB_FIELD_DEFAULT_F, BOTLAB_FIELD_DEFAULT_E, BOTLAB_FIELD_DEFAULT_S)    \
        return cfg;                                                                      \
    }

#define BOTLAB_FIELD_CHECK_F(type, name, dflt, lo, hi, bounds, status, unit, ...)        \
    if ((botlab_param_st_ = botlab_param_check_##type(cfg->name, lo, hi, bounds, status)) \
        != BOTLAB_OK) {                                                                  \
        return botlab_field_path_set(where, botlab_param_st_, #name);                    \
    }
#define BOTLAB_FIELD_CHECK_E(type, name, dflt, count, ...)                               \
    if ((int)cfg->name < 0 || (int)cfg->name >= (int)(count)) {                          \
        return botlab_field_path_set(where, BOTLAB_ERR_MODE, #name);                     \
    }
#define BOTLAB_FIELD_CHECK_S(type, name, prefix, doc)                                    \
    if ((botlab_param_st_ = botlab_##prefix##_validate(&cfg->name, where)) != BOTLAB_OK) { \
        return botlab_field_path_prefix(where, botlab_param_st_, #name);                 \
    }
/* The table's checks, in row order, inside a validate whose arguments are
 * named `cfg` and `where`; returns from it at the first refused field. */
#define BOTLAB_CHECK_FIELDS(TABLE)                                                       \
    do {                                                                                 \
        botlab_status_t botlab_param_st_ = BOTLAB_OK;                                    \
        TABLE(BOTLAB_FIELD_CHECK_F, BOTLAB_FIELD_CHECK_E, BOTLAB_FIELD_CHECK_S)          \
        (void)botlab_param_st_;                                                          \
    } while (0)

/* An enum's members: typedef enum { T(BOTLAB_DECLARE_ENUM_VALUE) ... } x_t; */
#define BOTLAB_DECLARE_ENUM_VALUE(prefix, name, value, doc) prefix##name = value,

/* A fact several modules share (geometry.h, period.h) is a group of rows
 * that each module's table includes in place; a config that holds the
 * modules' configs sets it once and hands it down to their copies.
 * BOTLAB_HAND_DOWN(H, sub, GROUP): H(sub, name, name) for each row of
 * GROUP, in row order ("sub-config `sub` takes the firmware's `name`").
 * The rows' names become a macro argument list, which a fixed-arity step
 * walks: a group holds at most 8 rows (a 9th is a compile error, not a
 * silently dropped row). */
#define BOTLAB_HAND_DOWN_NAME_F_(type, name, dflt, lo, hi, bounds, status, unit, ...) , name
#define BOTLAB_HAND_DOWN_NAME_E_(type, name, dflt, count, ...) , name
#define BOTLAB_HAND_DOWN_NAME_S_(type, name, prefix, doc) , name
#define BOTLAB_HAND_DOWN(H, sub, GROUP)                                                \
    BOTLAB_HAND_DOWN_APPLY_(BOTLAB_HAND_DOWN_EACH_,                                    \
                            (H, sub GROUP(BOTLAB_HAND_DOWN_NAME_F_, BOTLAB_HAND_DOWN_NAME_E_, \
                                          BOTLAB_HAND_DOWN_NAME_S_)))
#define BOTLAB_HAND_DOWN_APPLY_(macro, args) macro args
#define BOTLAB_HAND_DOWN_CAT_(a, b) a##b
#define BOTLAB_HAND_DOWN_CAT(a, b) BOTLAB_HAND_DOWN_CAT_(a, b)
#define BOTLAB_HAND_DOWN_COUNT_(a1, a2, a3, a4, a5, a6, a7, a8, n, ...) n
#define BOTLAB_HAND_DOWN_COUNT(...) BOTLAB_HAND_DOWN_COUNT_(__VA_ARGS__, 8, 7, 6, 5, 4, 3, 2, 1, 0)
#define BOTLAB_HAND_DOWN_EACH_(H, sub, ...) \
    BOTLAB_HAND_DOWN_CAT(BOTLAB_HAND_DOWN_EACH_, BOTLAB_HAND_DOWN_COUNT(__VA_ARGS__))(H, sub, __VA_ARGS__)
#define BOTLAB_HAND_DOWN_EACH_1(H, s, a) H(s, a, a)
#define BOTLAB_HAND_DOWN_EACH_2(H, s, a, ...) H(s, a, a) BOTLAB_HAND_DOWN_EACH_1(H, s, __VA_ARGS__)
#define BOTLAB_HAND_DOWN_EACH_3(H, s, a, ...) H(s, a, a) BOTLAB_HAND_DOWN_EACH_2(H, s, __VA_ARGS__)
#define BOTLAB_HAND_DOWN_EACH_4(H, s, a, ...) H(s, a, a) BOTLAB_HAND_DOWN_EACH_3(H, s, __VA_ARGS__)
#define BOTLAB_HAND_DOWN_EACH_5(H, s, a, ...) H(s, a, a) BOTLAB_HAND_DOWN_EACH_4(H, s, __VA_ARGS__)
#define BOTLAB_HAND_DOWN_EACH_6(H, s, a, ...) H(s, a, a) BOTLAB_HAND_DOWN_EACH_5(H, s, __VA_ARGS__)
#define BOTLAB_HAND_DOWN_EACH_7(H, s, a, ...) H(s, a, a) BOTLAB_HAND_DOWN_EACH_6(H, s, __VA_ARGS__)
#define BOTLAB_HAND_DOWN_EACH_8(H, s, a, ...) H(s, a, a) BOTLAB_HAND_DOWN_EACH_7(H, s, __VA_ARGS__)

#ifdef __cplusplus
}
#endif

#endif /* BOTLAB_PARAMS_H */

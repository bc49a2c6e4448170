// Tests of the field tables' machinery (core/include/botlab/params.h): the
// error path (botlab_field_path_set / _prefix), the generic check of one row
// for each bounds kind, and the expansions of a table (defaults, checks in
// row order, nested paths).
#include <gtest/gtest.h>

#include <cfloat>
#include <cmath>
#include <cstring>
#include <string>

extern "C" {
#include "botlab/encoder.h"
#include "botlab/firmware.h"
#include "botlab/lowpass.h"
#include "botlab/odometry.h"
#include "botlab/params.h"
#include "botlab/wheel_calibration.h"
}
#include "botlab_test.hpp"

using botlab_test::kInf;
using botlab_test::kNaN;

// ---- a small table of every row kind, three levels deep --------------------

#define TEST_LEAF_FIELDS(F, E, S) \
    F(float, gain, 2.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_GAIN, "", "a gain")
typedef struct {
    BOTLAB_DECLARE_FIELDS(TEST_LEAF_FIELDS)
} test_leaf_config_t;

#define TEST_MID_FIELDS(F, E, S) \
    F(double, period_s, 0.5, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_PERIOD, "s", "a period") \
    S(test_leaf_config_t, leaf, test_leaf, "the leaf")
typedef struct {
    BOTLAB_DECLARE_FIELDS(TEST_MID_FIELDS)
} test_mid_config_t;

#define TEST_MODE_VALUES(V) \
    V(TEST_MODE_, A, 0, "first") \
    V(TEST_MODE_, B, 1, "second")
typedef enum { TEST_MODE_VALUES(BOTLAB_DECLARE_ENUM_VALUE) TEST_MODE_COUNT } test_mode_t;

#define TEST_TOP_FIELDS(F, E, S) \
    F(int32_t, count, 3, 0, 10, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_RESOLUTION, "", "0 < count <= 10") \
    F(uint32_t, ticks, 7u, 1u, 100u, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE, "", "1 <= ticks <= 100") \
    F(bool, flag, true, false, true, BOTLAB_BOUNDS_ANY, BOTLAB_OK, "", "a flag") \
    F(float, offset, -1.5f, 0.0f, 0.0f, BOTLAB_BOUNDS_FINITE, BOTLAB_ERR_NONFINITE, "m", "any finite") \
    E(test_mode_t, mode, TEST_MODE_B, TEST_MODE_COUNT, "a mode") \
    S(test_mid_config_t, mid, test_mid, "the middle")
typedef struct {
    BOTLAB_DECLARE_FIELDS(TEST_TOP_FIELDS)
} test_top_config_t;

BOTLAB_DEFINE_DEFAULT(test_leaf_config_t, test_leaf, TEST_LEAF_FIELDS)
BOTLAB_DEFINE_DEFAULT(test_mid_config_t, test_mid, TEST_MID_FIELDS)
BOTLAB_DEFINE_DEFAULT(test_top_config_t, test_top, TEST_TOP_FIELDS)

botlab_status_t botlab_test_leaf_validate(const test_leaf_config_t *cfg, botlab_field_path_t *where)
{
    BOTLAB_CHECK_FIELDS(TEST_LEAF_FIELDS);
    return botlab_field_path_set(where, BOTLAB_OK, nullptr);
}

botlab_status_t botlab_test_mid_validate(const test_mid_config_t *cfg, botlab_field_path_t *where)
{
    BOTLAB_CHECK_FIELDS(TEST_MID_FIELDS);
    return botlab_field_path_set(where, BOTLAB_OK, nullptr);
}

botlab_status_t botlab_test_top_validate(const test_top_config_t *cfg, botlab_field_path_t *where)
{
    BOTLAB_CHECK_FIELDS(TEST_TOP_FIELDS);
    return botlab_field_path_set(where, BOTLAB_OK, nullptr);
}

namespace {

// A path with a guard behind it, to see that nothing writes past the end.
struct GuardedPath {
    botlab_field_path_t where;
    char guard[16];
};

GuardedPath guarded()
{
    GuardedPath g{};
    std::memset(g.guard, 'G', sizeof g.guard);
    return g;
}

bool guard_intact(const GuardedPath &g)
{
    for (char c : g.guard) {
        if (c != 'G') {
            return false;
        }
    }
    return true;
}

}  // namespace

// ---- the error path ----------------------------------------------------------

TEST(FieldPath, SetWritesTheNameAndReturnsTheStatus)
{
    botlab_field_path_t where{};
    EXPECT_EQ(botlab_field_path_set(&where, BOTLAB_ERR_GAIN, "kp"), BOTLAB_ERR_GAIN);
    EXPECT_STREQ(where.path, "kp");
    EXPECT_EQ(botlab_field_path_set(&where, BOTLAB_OK, nullptr), BOTLAB_OK);
    EXPECT_STREQ(where.path, "");
}

TEST(FieldPath, NullWhereOnlyReturnsTheStatus)
{
    EXPECT_EQ(botlab_field_path_set(nullptr, BOTLAB_ERR_RANGE, "x"), BOTLAB_ERR_RANGE);
    EXPECT_EQ(botlab_field_path_prefix(nullptr, BOTLAB_ERR_RANGE, "x"), BOTLAB_ERR_RANGE);
    EXPECT_EQ(botlab_field_path_prefix(nullptr, BOTLAB_OK, "x"), BOTLAB_OK);
}

TEST(FieldPath, PrefixNestsThreeDeep)
{
    botlab_field_path_t where{};
    botlab_status_t st = botlab_field_path_set(&where, BOTLAB_ERR_GAIN, "kp");
    st = botlab_field_path_prefix(&where, st, "left_wheel");
    st = botlab_field_path_prefix(&where, st, "gains");
    st = botlab_field_path_prefix(&where, st, "drive");
    EXPECT_EQ(st, BOTLAB_ERR_GAIN);
    EXPECT_STREQ(where.path, "drive.gains.left_wheel.kp");
}

TEST(FieldPath, OkLeavesTheEmptyPath)
{
    botlab_field_path_t where{};
    (void)botlab_field_path_set(&where, BOTLAB_OK, nullptr);
    EXPECT_EQ(botlab_field_path_prefix(&where, BOTLAB_OK, "drive"), BOTLAB_OK);
    EXPECT_STREQ(where.path, "");
    // A NULL name adds nothing.
    (void)botlab_field_path_set(&where, BOTLAB_ERR_BASE, "b");
    EXPECT_EQ(botlab_field_path_prefix(&where, BOTLAB_ERR_BASE, nullptr), BOTLAB_ERR_BASE);
    EXPECT_STREQ(where.path, "b");
}

TEST(FieldPath, LongNameIsCutAtTheCapacity)
{
    GuardedPath g = guarded();
    const std::string name(3 * BOTLAB_FIELD_PATH_CAPACITY, 'n');
    EXPECT_EQ(botlab_field_path_set(&g.where, BOTLAB_ERR_RANGE, name.c_str()), BOTLAB_ERR_RANGE);
    EXPECT_EQ(std::strlen(g.where.path), static_cast<size_t>(BOTLAB_FIELD_PATH_CAPACITY - 1));
    EXPECT_EQ(std::string(g.where.path), name.substr(0, BOTLAB_FIELD_PATH_CAPACITY - 1));
    EXPECT_TRUE(guard_intact(g));
}

TEST(FieldPath, PrefixOfAFullPathIsCutNeverOverrun)
{
    GuardedPath g = guarded();
    const std::string inner(BOTLAB_FIELD_PATH_CAPACITY - 6, 'i');
    (void)botlab_field_path_set(&g.where, BOTLAB_ERR_RANGE, inner.c_str());
    EXPECT_EQ(botlab_field_path_prefix(&g.where, BOTLAB_ERR_RANGE, "outer"), BOTLAB_ERR_RANGE);
    const std::string expected = ("outer." + inner).substr(0, BOTLAB_FIELD_PATH_CAPACITY - 1);
    EXPECT_EQ(std::string(g.where.path), expected);
    EXPECT_TRUE(guard_intact(g));
    // Prefixing again keeps the front and cuts the back.
    (void)botlab_field_path_prefix(&g.where, BOTLAB_ERR_RANGE, "top");
    EXPECT_EQ(std::string(g.where.path), ("top." + expected).substr(0, BOTLAB_FIELD_PATH_CAPACITY - 1));
    EXPECT_TRUE(guard_intact(g));
}

TEST(FieldPath, PrefixLongerThanTheCapacityIsCut)
{
    GuardedPath g = guarded();
    const std::string name(2 * BOTLAB_FIELD_PATH_CAPACITY, 'p');
    (void)botlab_field_path_set(&g.where, BOTLAB_ERR_RANGE, "x");
    (void)botlab_field_path_prefix(&g.where, BOTLAB_ERR_RANGE, name.c_str());
    EXPECT_EQ(std::string(g.where.path), name.substr(0, BOTLAB_FIELD_PATH_CAPACITY - 1));
    EXPECT_TRUE(guard_intact(g));
}

// ---- the generic check of one row ---------------------------------------------

TEST(ParamCheck, AnyAcceptsEverything)
{
    for (float v : {0.0f, -1e30f, kNaN, kInf, -kInf}) {
        EXPECT_EQ(botlab_param_check_float(v, 0.0f, 1.0f, BOTLAB_BOUNDS_ANY, BOTLAB_ERR_RANGE), BOTLAB_OK);
    }
    EXPECT_EQ(botlab_param_check_double(HUGE_VAL, 0.0, 1.0, BOTLAB_BOUNDS_ANY, BOTLAB_ERR_RANGE), BOTLAB_OK);
    EXPECT_EQ(botlab_param_check_int32_t(-5, 0, 1, BOTLAB_BOUNDS_ANY, BOTLAB_ERR_RANGE), BOTLAB_OK);
    EXPECT_EQ(botlab_param_check_bool(true, false, false, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE), BOTLAB_OK);
}

TEST(ParamCheck, FiniteRefusesNaNAndInfOnly)
{
    for (float v : {kNaN, kInf, -kInf}) {
        EXPECT_EQ(botlab_param_check_float(v, 0.0f, 0.0f, BOTLAB_BOUNDS_FINITE, BOTLAB_ERR_RANGE),
                  BOTLAB_ERR_NONFINITE);
        EXPECT_EQ(botlab_param_check_double(static_cast<double>(v), 0.0, 0.0, BOTLAB_BOUNDS_FINITE,
                                            BOTLAB_ERR_RANGE),
                  BOTLAB_ERR_NONFINITE);
    }
    // lo and hi mean nothing here.
    EXPECT_EQ(botlab_param_check_float(-3e38f, 0.0f, 0.0f, BOTLAB_BOUNDS_FINITE, BOTLAB_ERR_RANGE), BOTLAB_OK);
    EXPECT_EQ(botlab_param_check_double(1e300, 0.0, 0.0, BOTLAB_BOUNDS_FINITE, BOTLAB_ERR_RANGE), BOTLAB_OK);
}

TEST(ParamCheck, ClosedIncludesBothEnds)
{
    const auto f = [](float v) {
        return botlab_param_check_float(v, -1.0f, 2.0f, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_LIMITS);
    };
    EXPECT_EQ(f(-1.0f), BOTLAB_OK);
    EXPECT_EQ(f(2.0f), BOTLAB_OK);
    EXPECT_EQ(f(0.5f), BOTLAB_OK);
    EXPECT_EQ(f(std::nextafter(-1.0f, -2.0f)), BOTLAB_ERR_LIMITS);
    EXPECT_EQ(f(std::nextafter(2.0f, 3.0f)), BOTLAB_ERR_LIMITS);
    EXPECT_EQ(f(kNaN), BOTLAB_ERR_NONFINITE);
    EXPECT_EQ(f(kInf), BOTLAB_ERR_NONFINITE);
    EXPECT_EQ(f(-kInf), BOTLAB_ERR_NONFINITE);
    // An infinite hi is "no upper bound", yet inf itself is refused.
    EXPECT_EQ(botlab_param_check_float(3e38f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_GAIN),
              BOTLAB_OK);
    EXPECT_EQ(botlab_param_check_float(kInf, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_GAIN),
              BOTLAB_ERR_NONFINITE);
    EXPECT_EQ(botlab_param_check_double(1.0, 1.0, 1.0, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE), BOTLAB_OK);
    EXPECT_EQ(botlab_param_check_double(1.0000001, 1.0, 1.0, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE),
              BOTLAB_ERR_RANGE);
    EXPECT_EQ(botlab_param_check_int32_t(10, 0, 10, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE), BOTLAB_OK);
    EXPECT_EQ(botlab_param_check_int32_t(11, 0, 10, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE), BOTLAB_ERR_RANGE);
    EXPECT_EQ(botlab_param_check_uint32_t(0u, 0u, 5u, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE), BOTLAB_OK);
    EXPECT_EQ(botlab_param_check_uint32_t(6u, 0u, 5u, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE), BOTLAB_ERR_RANGE);
    EXPECT_EQ(botlab_param_check_int8_t(-1, -1, 1, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_POLARITY), BOTLAB_OK);
    EXPECT_EQ(botlab_param_check_int8_t(-128, -1, 1, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_POLARITY),
              BOTLAB_ERR_POLARITY);
}

TEST(ParamCheck, AboveExcludesTheLowEnd)
{
    const auto f = [](float v) {
        return botlab_param_check_float(v, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_PERIOD);
    };
    EXPECT_EQ(f(0.0f), BOTLAB_ERR_PERIOD);
    EXPECT_EQ(f(-0.0f), BOTLAB_ERR_PERIOD);
    EXPECT_EQ(f(-1.0f), BOTLAB_ERR_PERIOD);
    EXPECT_EQ(f(1e-45f), BOTLAB_OK);  // the smallest denormal is above 0
    EXPECT_EQ(f(kNaN), BOTLAB_ERR_NONFINITE);
    EXPECT_EQ(f(kInf), BOTLAB_ERR_NONFINITE);
    EXPECT_EQ(botlab_param_check_float(2.0f, 0.0f, 1.0f, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_PERIOD),
              BOTLAB_ERR_PERIOD);  // hi still closed
    EXPECT_EQ(botlab_param_check_float(1.0f, 0.0f, 1.0f, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_PERIOD), BOTLAB_OK);
    EXPECT_EQ(botlab_param_check_double(0.0, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_PERIOD),
              BOTLAB_ERR_PERIOD);
    EXPECT_EQ(botlab_param_check_double(std::nan(""), 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_ABOVE,
                                        BOTLAB_ERR_PERIOD),
              BOTLAB_ERR_NONFINITE);
    EXPECT_EQ(botlab_param_check_int32_t(0, 0, 5, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_RESOLUTION),
              BOTLAB_ERR_RESOLUTION);
    EXPECT_EQ(botlab_param_check_int32_t(1, 0, 5, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_RESOLUTION), BOTLAB_OK);
    EXPECT_EQ(botlab_param_check_uint32_t(0u, 0u, 5u, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_RANGE), BOTLAB_ERR_RANGE);
}

// ---- a table's expansions -------------------------------------------------------

TEST(FieldTable, DefaultIsTheTablesDefaults)
{
    const test_top_config_t cfg = botlab_test_top_default_config();
    EXPECT_EQ(cfg.count, 3);
    EXPECT_EQ(cfg.ticks, 7u);
    EXPECT_TRUE(cfg.flag);
    EXPECT_EQ(cfg.offset, -1.5f);
    EXPECT_EQ(cfg.mode, TEST_MODE_B);
    EXPECT_EQ(cfg.mid.period_s, 0.5);
    EXPECT_EQ(cfg.mid.leaf.gain, 2.0f);
    EXPECT_EQ(botlab_test::refusal(botlab_test_top_validate, cfg).path, "");
}

TEST(FieldTable, ChecksNameTheRefusedRowAndNest)
{
    test_top_config_t cfg = botlab_test_top_default_config();
    const auto expect = [](const test_top_config_t &c, botlab_status_t st, const char *path) {
        const botlab_test::Refusal r = botlab_test::refusal(botlab_test_top_validate, c);
        EXPECT_EQ(r.status, st) << path;
        EXPECT_EQ(r.path, path);
    };
    cfg.count = 0;
    expect(cfg, BOTLAB_ERR_RESOLUTION, "count");
    cfg = botlab_test_top_default_config();
    cfg.ticks = 0u;
    expect(cfg, BOTLAB_ERR_RANGE, "ticks");
    cfg = botlab_test_top_default_config();
    cfg.offset = kNaN;
    expect(cfg, BOTLAB_ERR_NONFINITE, "offset");
    cfg = botlab_test_top_default_config();
    cfg.mode = static_cast<test_mode_t>(TEST_MODE_COUNT);
    expect(cfg, BOTLAB_ERR_MODE, "mode");
    cfg = botlab_test_top_default_config();
    cfg.mid.period_s = 0.0;
    expect(cfg, BOTLAB_ERR_PERIOD, "mid.period_s");
    cfg = botlab_test_top_default_config();
    cfg.mid.leaf.gain = -kInf;
    expect(cfg, BOTLAB_ERR_NONFINITE, "mid.leaf.gain");
    cfg.mid.leaf.gain = -1.0f;
    expect(cfg, BOTLAB_ERR_GAIN, "mid.leaf.gain");
    // Row order: the first refused row is reported.
    cfg.count = -1;
    expect(cfg, BOTLAB_ERR_RESOLUTION, "count");
}

// Every F and E row of a real table: its default_config holds the row's default.
#define EXPECT_ROW_DEFAULT_F(type, name, dflt, lo, hi, bounds, status, unit, ...) \
    EXPECT_EQ(cfg.name, static_cast<type>(dflt)) << #name;
#define EXPECT_ROW_DEFAULT_E(type, name, dflt, count, ...) EXPECT_EQ(cfg.name, dflt) << #name;
#define EXPECT_ROW_DEFAULT_S(type, name, prefix, doc)
#define EXPECT_TABLE_DEFAULTS(cfg_value, TABLE)                                          \
    do {                                                                                 \
        const auto cfg = (cfg_value);                                                    \
        TABLE(EXPECT_ROW_DEFAULT_F, EXPECT_ROW_DEFAULT_E, EXPECT_ROW_DEFAULT_S)          \
    } while (0)

TEST(FieldTable, ModuleDefaultsAreTheirTables)
{
    EXPECT_TABLE_DEFAULTS(botlab_lowpass_default_config(), BOTLAB_LOWPASS_CONFIG_FIELDS);
    EXPECT_TABLE_DEFAULTS(botlab_calibration_line_default_config(), BOTLAB_CALIBRATION_LINE_CONFIG_FIELDS);
    EXPECT_TABLE_DEFAULTS(botlab_encoder_default_config(), BOTLAB_ENCODER_CONFIG_FIELDS);
    EXPECT_TABLE_DEFAULTS(botlab_odometry_default_config(), BOTLAB_ODOMETRY_CONFIG_FIELDS);
    EXPECT_TABLE_DEFAULTS(botlab_firmware_default_config(), BOTLAB_FIRMWARE_CONFIG_FIELDS);
    // Nested defaults are the nested tables'.
    const botlab_firmware_config_t fw = botlab_firmware_default_config();
    EXPECT_TABLE_DEFAULTS(fw.left_encoder, BOTLAB_ENCODER_CONFIG_FIELDS);
    EXPECT_TABLE_DEFAULTS(fw.odometry, BOTLAB_ODOMETRY_CONFIG_FIELDS);
    EXPECT_TABLE_DEFAULTS(botlab_wheel_calibration_default_config().reverse,
                          BOTLAB_CALIBRATION_LINE_CONFIG_FIELDS);
}

// botlab_float_is_finite (params.h) is the core's isfinite for floats: an
// exponent test. It must answer as the library does for every float: the
// special values by name, every exponent with edge mantissas, and random bits.
TEST(FloatIsFinite, AgreesWithTheLibraryOnSpecialValues)
{
    const float values[] = {0.0f, -0.0f, 1.0f, -1.0f, FLT_MIN, -FLT_MIN, FLT_MAX, -FLT_MAX,
                            FLT_TRUE_MIN, -FLT_TRUE_MIN, INFINITY, -INFINITY, NAN, -NAN};
    for (float v : values) {
        EXPECT_EQ(botlab_float_is_finite(v), static_cast<bool>(std::isfinite(v))) << v;
    }
    EXPECT_FALSE(botlab_float_is_finite(INFINITY));
    EXPECT_FALSE(botlab_float_is_finite(NAN));
    EXPECT_TRUE(botlab_float_is_finite(FLT_MAX));
}

TEST(FloatIsFinite, AgreesWithTheLibraryOnEveryExponentAndRandomBits)
{
    auto from_bits = [](uint32_t u) {
        float f;
        std::memcpy(&f, &u, sizeof f);
        return f;
    };
    for (uint32_t sign = 0; sign < 2; ++sign) {
        for (uint32_t exponent = 0; exponent < 256; ++exponent) {
            for (uint32_t mantissa : {0u, 1u, 0x400000u, 0x7FFFFFu}) {
                const float f = from_bits(sign << 31 | exponent << 23 | mantissa);
                ASSERT_EQ(botlab_float_is_finite(f), static_cast<bool>(std::isfinite(f))) << exponent;
            }
        }
    }
    uint32_t state = 12345u; // xorshift32: a fixed sequence on every machine
    for (int i = 0; i < 1000000; ++i) {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        const float f = from_bits(state);
        ASSERT_EQ(botlab_float_is_finite(f), static_cast<bool>(std::isfinite(f))) << state;
    }
}

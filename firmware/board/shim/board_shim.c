/* The C side of the board image (docs/firmware.md, "The image"): the
 * generated config, the board's protocol logic (botlab/mbot_board.h) in one
 * static instance, and a flat call per loop event, so that the Rust glue
 * needs no struct layout of the core: it passes scalars and byte buffers. */
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "botlab/firmware.h"
#include "botlab/mbot_board.h"
#include "botlab_config.h"

const botlab_firmware_config_t botlab_fw_config = BOTLAB_FW_CONFIG_INIT;

static botlab_mbot_board_t botlab_board;
static uint8_t botlab_decoder_buf[BOTLAB_MBOT_BOARD_DECODER_BYTES];

uint32_t botlab_shim_init(const uint8_t *fram, size_t fram_len, const uint8_t version[3],
                          const uint8_t commit[8], bool watchdog_reset);
void botlab_shim_receive(const uint8_t *bytes, size_t n, uint64_t now_us);
uint32_t botlab_shim_pass(uint64_t now_us, uint32_t left_count, uint32_t right_count, const uint16_t adc_codes[4],
                          uint8_t *tx, size_t tx_capacity, size_t *tx_len, float duties[2]);
bool botlab_shim_persist_request(uint16_t *address, const uint8_t **bytes, size_t *len);
void botlab_shim_persisted(bool ok);
void botlab_shim_note_pass(uint32_t pass_us, bool overran);
uint32_t botlab_shim_period_ns(void);
size_t botlab_shim_tx_bytes(void);
size_t botlab_shim_console_line(uint64_t now_us, char *out, size_t capacity);
size_t botlab_shim_refused_line(char *out, size_t capacity);

static botlab_mbot_board_persist_t botlab_persist;
/* What init said, and the version it was given: the refused line needs both,
 * and the board instance holds neither when init refused its config. */
static botlab_status_t botlab_init_status = BOTLAB_OK;
static uint8_t botlab_version[3];

uint32_t botlab_shim_init(const uint8_t *fram, size_t fram_len, const uint8_t version[3],
                          const uint8_t commit[8], bool watchdog_reset)
{
    botlab_mbot_board_identity_t identity = {.watchdog_reset = watchdog_reset};
    for (size_t i = 0u; i < 3u; ++i) {
        identity.version[i] = version[i];
        botlab_version[i] = version[i];
    }
    for (size_t i = 0u; i < 8u; ++i) {
        identity.commit[i] = commit[i];
    }
    const botlab_mbot_board_config_t board_cfg = botlab_mbot_board_default_config();
    botlab_init_status = botlab_mbot_board_init(&botlab_board, &botlab_fw_config, &board_cfg, &identity,
                                                botlab_decoder_buf, sizeof botlab_decoder_buf, fram, fram_len);
    return (uint32_t)botlab_init_status;
}

void botlab_shim_receive(const uint8_t *bytes, size_t n, uint64_t now_us)
{
    botlab_mbot_board_receive(&botlab_board, bytes, n, now_us);
}

/* The IMU is absent: the stock board's BHI160B needs a vendor RAM patch at
 * boot that botlab cannot ship (docs/firmware.md, "The IMU"). */
uint32_t botlab_shim_pass(uint64_t now_us, uint32_t left_count, uint32_t right_count, const uint16_t adc_codes[4],
                          uint8_t *tx, size_t tx_capacity, size_t *tx_len, float duties[2])
{
    botlab_mbot_board_input_t in = {.now_us = now_us, .left_count = left_count, .right_count = right_count};
    for (size_t i = 0u; i < 4u; ++i) {
        in.adc_codes[i] = adc_codes[i];
    }
    botlab_mbot_board_output_t out;
    const botlab_status_t status = botlab_mbot_board_pass(&botlab_board, &in, &out, tx, tx_capacity, tx_len);
    duties[0] = out.duty_left;
    duties[1] = out.duty_right;
    botlab_persist = out.persist;
    return (uint32_t)status;
}

bool botlab_shim_persist_request(uint16_t *address, const uint8_t **bytes, size_t *len)
{
    if (!botlab_persist.pending) {
        return false;
    }
    *address = botlab_persist.address;
    *bytes = botlab_persist.bytes;
    *len = botlab_persist.bytes_len;
    return true;
}

void botlab_shim_persisted(bool ok)
{
    botlab_persist.pending = false;
    botlab_mbot_board_persisted(&botlab_board, ok);
}

void botlab_shim_note_pass(uint32_t pass_us, bool overran)
{
    botlab_mbot_board_note_pass(&botlab_board, pass_us, overran);
}

/* The pass, from the config's dt_s (1/220 s for the board image). */
uint32_t botlab_shim_period_ns(void)
{
    return (uint32_t)(botlab_fw_config.dt_s * 1.0e9f + 0.5f);
}

size_t botlab_shim_tx_bytes(void)
{
    return BOTLAB_MBOT_BOARD_TX_BYTES;
}

/* --- the console's status line, without stdio --------------------------- */

typedef struct {
    char *out;
    size_t capacity, len;
} line_t;

static void put(line_t *line, const char *text)
{
    for (; *text != '\0'; ++text) {
        if (line->len + 1u < line->capacity) {
            line->out[line->len++] = *text;
        }
    }
}

static void put_u32(line_t *line, uint32_t value)
{
    char digits[11];
    size_t n = 0u;
    do {
        digits[n++] = (char)('0' + value % 10u);
        value /= 10u;
    } while (value != 0u);
    while (n > 0u) {
        const char one[2] = {digits[--n], '\0'};
        put(line, one);
    }
}

/* Volts with two decimals (a battery: 0 .. 100 V). */
static void put_volts(line_t *line, float volts)
{
    if (!(volts >= 0.0f && volts < 100.0f)) {
        put(line, "?");
        return;
    }
    const uint32_t centivolts = (uint32_t)(volts * 100.0f + 0.5f);
    put_u32(line, centivolts / 100u);
    put(line, ".");
    if (centivolts % 100u < 10u) {
        put(line, "0");
    }
    put_u32(line, centivolts % 100u);
}

static void put_version(line_t *line, const uint8_t version[3])
{
    put(line, "botlab-mbot ");
    put_u32(line, version[0]);
    put(line, ".");
    put_u32(line, version[1]);
    put(line, ".");
    put_u32(line, version[2]);
}

static const char *stop_name(uint8_t stop)
{
    static const char *const names[] = {"none", "no-timesync", "command-timeout", "battery-low", "no-command"};
    return stop < sizeof names / sizeof names[0] ? names[stop] : "?";
}

static const char *source_name(uint8_t source)
{
    static const char *const names[] = {"profile", "stock-fram", "botlab-fram"};
    return source < sizeof names / sizeof names[0] ? names[source] : "?";
}

/* "botlab-mbot 0.1.0 passes 220 link up stop none overruns 0 max_pass_us 310
 * refused 0 dropped 0 battery 11.93 V calibration botlab-fram\r\n" */
size_t botlab_shim_console_line(uint64_t now_us, char *out, size_t capacity)
{
    if (out == NULL || capacity == 0u) {
        return 0u;
    }
    const botlab_mbot_status_t st = botlab_mbot_board_status(&botlab_board, now_us);
    const botlab_mbot_counters_t *d = &st.decoder;
    const uint32_t dropped = d->dropped_bad_header + d->dropped_oversized + d->dropped_bad_checksum +
                             d->dropped_unknown_topic + d->dropped_wrong_size;
    line_t line = {out, capacity, 0u};
    put_version(&line, st.version);
    put(&line, " passes ");
    put_u32(&line, st.passes);
    put(&line, st.link_up ? " link up" : " link down");
    put(&line, " stop ");
    put(&line, stop_name(st.stopped_by));
    put(&line, " overruns ");
    put_u32(&line, st.overruns);
    put(&line, " max_pass_us ");
    put_u32(&line, st.max_pass_us);
    put(&line, " refused ");
    put_u32(&line, st.refused);
    put(&line, " dropped ");
    put_u32(&line, dropped);
    put(&line, " battery ");
    put_volts(&line, st.battery_v);
    put(&line, " V calibration ");
    put(&line, source_name(st.calibration_source));
    put(&line, st.watchdog_reset ? " watchdog-reset\r\n" : "\r\n");
    out[line.len] = '\0';
    return line.len;
}

/* "botlab-mbot 0.1.0 cannot start: its config is refused (non-finite value):
 * the motors stay off and nothing is published\r\n": the console's line, once a
 * second, when init refused the image's own config (main.rs then runs no pass). */
size_t botlab_shim_refused_line(char *out, size_t capacity)
{
    if (out == NULL || capacity == 0u) {
        return 0u;
    }
    line_t line = {out, capacity, 0u};
    put_version(&line, botlab_version);
    put(&line, " cannot start: its config is refused (");
    put(&line, botlab_status_name(botlab_init_status));
    put(&line, "): the motors stay off and nothing is published\r\n");
    out[line.len] = '\0';
    return line.len;
}

/* newlib's libm sets errno on a domain error (sqrtf of a negative); the image
 * links no C library, so errno is this one int, which nothing reads (the core
 * checks isfinite itself and is built with -fno-math-errno). */
int *__errno(void);
int *__errno(void)
{
    static int botlab_errno;
    return &botlab_errno;
}

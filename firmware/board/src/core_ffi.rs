//! The C side of the image (firmware/board/shim/board_shim.c over the core's
//! botlab/mbot_board.h): one safe wrapper per loop event.  The shim owns the one
//! board instance; these functions are called from the main loop only.

extern "C" {
    fn botlab_shim_init(fram: *const u8, fram_len: usize, version: *const u8, commit: *const u8,
                        watchdog_reset: bool) -> u32;
    fn botlab_shim_receive(bytes: *const u8, n: usize, now_us: u64);
    fn botlab_shim_pass(now_us: u64, left_count: u32, right_count: u32, adc_codes: *const u16, tx: *mut u8,
                        tx_capacity: usize, tx_len: *mut usize, duties: *mut f32) -> u32;
    fn botlab_shim_persist_request(address: *mut u16, bytes: *mut *const u8, len: *mut usize) -> bool;
    fn botlab_shim_persisted(ok: bool);
    fn botlab_shim_note_pass(pass_us: u32, overran: bool);
    fn botlab_shim_period_ns() -> u32;
    fn botlab_shim_tx_bytes() -> usize;
    fn botlab_shim_console_line(now_us: u64, out: *mut u8, capacity: usize) -> usize;
    fn botlab_shim_refused_line(out: *mut u8, capacity: usize) -> usize;
}

/// The largest frame bytes one pass writes (the 7 stock frames and the status).
pub const PASS_TX_BYTES: usize = 400;

pub fn init(fram: &[u8], version: [u8; 3], commit: [u8; 8], watchdog_reset: bool) -> u32 {
    assert!(unsafe { botlab_shim_tx_bytes() } <= PASS_TX_BYTES);
    unsafe { botlab_shim_init(fram.as_ptr(), fram.len(), version.as_ptr(), commit.as_ptr(), watchdog_reset) }
}

pub fn receive(bytes: &[u8], now_us: u64) {
    unsafe { botlab_shim_receive(bytes.as_ptr(), bytes.len(), now_us) }
}

/// One pass: the duties for the left and right H-bridges, the frames' byte count in tx.
pub fn pass(now_us: u64, counts: [u32; 2], adc_codes: &[u16; 4], tx: &mut [u8; PASS_TX_BYTES]) -> ([f32; 2], usize, u32) {
    let mut duties = [0.0f32; 2];
    let mut tx_len = 0usize;
    let status = unsafe {
        botlab_shim_pass(now_us, counts[0], counts[1], adc_codes.as_ptr(), tx.as_mut_ptr(), tx.len(),
                         &mut tx_len, duties.as_mut_ptr())
    };
    (duties, tx_len.min(tx.len()), status)
}

/// A calibration block the board asks to be written to the FRAM: (address, bytes).
pub fn persist_request() -> Option<(u16, &'static [u8])> {
    let mut address = 0u16;
    let mut bytes: *const u8 = core::ptr::null();
    let mut len = 0usize;
    if unsafe { botlab_shim_persist_request(&mut address, &mut bytes, &mut len) } && !bytes.is_null() {
        // The bytes live in the board's static instance until persisted() is called.
        Some((address, unsafe { core::slice::from_raw_parts(bytes, len) }))
    } else {
        None
    }
}

pub fn persisted(ok: bool) {
    unsafe { botlab_shim_persisted(ok) }
}

pub fn note_pass(pass_us: u32, overran: bool) {
    unsafe { botlab_shim_note_pass(pass_us, overran) }
}

pub fn period_ns() -> u32 {
    unsafe { botlab_shim_period_ns() }
}

pub fn console_line(now_us: u64, out: &mut [u8]) -> usize {
    unsafe { botlab_shim_console_line(now_us, out.as_mut_ptr(), out.len()) }
}

/// The console's line when init refused the image's config (init's status not 0).
pub fn refused_line(out: &mut [u8]) -> usize {
    unsafe { botlab_shim_refused_line(out.as_mut_ptr(), out.len()) }
}

//! The three wheel encoders, counted in PIO0 (docs/firmware.md).
//!
//! Each encoder is a quadrature pair on two consecutive pins, A first: 6/7 (left),
//! 8/9 (right), 10/11 (spare), one PIO0 state machine each (SM0, SM1, SM2), all running
//! one shared program. The count lives in the state machine's X register, so no edge
//! depends on the CPU being on time: the CPU only reads the counters.
//!
//! Decoding is x4: every edge of A and of B counts, +1 when A leads B (forward), -1
//! when B leads A. A 2-bit state s = B<<1 | A; the forward cycle is 0, 1, 3, 2, 0.
//!
//! The program (28 of PIO0's 32 instruction slots; it must sit at address 0 because it
//! jumps with `mov pc, isr`):
//!
//! - addresses 0..15 are a jump table indexed by prev<<2 | cur. A step along the forward
//!   cycle jumps to `inc`, a step backward to `dec`, no change (and an impossible
//!   two-pin change, which only a too-fast signal makes) to `report`.
//! - `inc` computes X + 1 as ~(~X - 1) (PIO has decrement but no increment); `dec` is
//!   X - 1. Both fall into `report`, which pushes X to the RX FIFO without blocking.
//! - `sample` builds prev<<2 | cur in the ISR from Y (the previous state, its two low
//!   bits) and the pins, keeps that word in Y (whose two low bits are now the current
//!   state), and jumps through it.
//!
//! Timing (1 PIO cycle = 8 ns at 125 MHz, divider 1): one pass is 8 cycles without a
//! count, 9 for a decrement, 12 for an increment. The pins are sampled once per pass, so
//! the decode is exact as long as two successive edges are more than 12 cycles (96 ns)
//! apart: about 10 million edges per second for an even quadrature signal. The MBot's
//! fastest wheel makes about 4 000 edges per second.
//!
//! Reading: the state machine pushes X on every pass (about every 100 ns); when the FIFO
//! is full the newer words are dropped, so what sits in the FIFO may be old. `counts`
//! reads five words from each FIFO (its depth plus one): the fifth was pushed after the
//! read began, so it is at most about one pass old. The wait is bounded.

use pio::{Instruction, InstructionOperands, JmpCondition, SideSet};
use rp2040_hal as hal;

use hal::gpio::bank0::{Gpio10, Gpio11, Gpio6, Gpio7, Gpio8, Gpio9};
use hal::gpio::{FunctionNull, FunctionPio0, Pin, PullDown, PullUp};
use hal::pac;
use hal::pio::{PIOBuilder, PIOExt, Running, Rx, ShiftDirection, StateMachine, PIO, SM0, SM1, SM2};

/// Number of encoder channels.
pub const ENCODER_COUNT: usize = 3;
/// The first pin (A) of each encoder; B is the next pin.
pub const PIN_A: [u8; ENCODER_COUNT] = [6, 8, 10];
/// Depth of a state machine's RX FIFO (not joined).
const FIFO_DEPTH: u32 = 4;
/// Poll budget for the FIFO_DEPTH + 1 words one read takes. A poll is several system
/// cycles and the state machine pushes every 8..12, so 5 words come within ~60 cycles;
/// 256 polls only run out if the state machine has stopped.
const FRESH_WORD_POLLS: u32 = 256;

/// A pin as `hal::gpio::Pins::new` hands it out (after reset: no function, pull-down).
pub type ResetPin<I> = Pin<I, FunctionNull, PullDown>;
type EncPin<I> = Pin<I, FunctionPio0, PullUp>;

/// The three encoder counters. Owns PIO0 (all of it: the program takes 28 of its 32
/// instruction slots; SM3 is left unused) and GPIO 6..11.
pub struct Encoders {
    _pio: PIO<pac::PIO0>,
    _sms: (
        StateMachine<(pac::PIO0, SM0), Running>,
        StateMachine<(pac::PIO0, SM1), Running>,
        StateMachine<(pac::PIO0, SM2), Running>,
    ),
    rx0: Rx<(pac::PIO0, SM0)>,
    rx1: Rx<(pac::PIO0, SM1)>,
    rx2: Rx<(pac::PIO0, SM2)>,
    _pins: (
        EncPin<Gpio6>,
        EncPin<Gpio7>,
        EncPin<Gpio8>,
        EncPin<Gpio9>,
        EncPin<Gpio10>,
        EncPin<Gpio11>,
    ),
    /// Last word read per counter, reported if a state machine ever stops pushing.
    last: [u32; ENCODER_COUNT],
}

/// The decoder, assembled at build time, and the address of `sample`, where each state
/// machine starts. See the module comment for the design.
fn program() -> (pio::Program<32>, u8) {
    let assembled = pio::pio_asm!(
        ".origin 0",
        // Jump table, index prev<<2 | cur, state = B<<1 | A.
        "    jmp report", // 0:  00 -> 00  no change
        "    jmp inc",    // 1:  00 -> 01  A rose, B low: forward
        "    jmp dec",    // 2:  00 -> 10  B rose, A low: backward
        "    jmp report", // 3:  00 -> 11  both changed: lost, not counted
        "    jmp dec",    // 4:  01 -> 00  A fell, B low: backward
        "    jmp report", // 5:  01 -> 01
        "    jmp report", // 6:  01 -> 10  both changed
        "    jmp inc",    // 7:  01 -> 11  B rose, A high: forward
        "    jmp inc",    // 8:  10 -> 00  B fell, A low: forward
        "    jmp report", // 9:  10 -> 01  both changed
        "    jmp report", // 10: 10 -> 10
        "    jmp dec",    // 11: 10 -> 11  A rose, B high: backward
        "    jmp report", // 12: 11 -> 00  both changed
        "    jmp dec",    // 13: 11 -> 01  B fell, A high: backward
        "    jmp inc",    // 14: 11 -> 10  A fell, B high: forward
        "    jmp report", // 15: 11 -> 11
        "inc:",
        "    mov x, ~x",
        "    jmp x--, inc_back", // the branch and the fall-through both go on
        "inc_back:",
        "    mov x, ~x",
        "    jmp report",
        "dec:",
        "    jmp x--, report", // taken or not (X was 0), the next instruction is report
        "report:",
        "    mov isr, x",
        "    push noblock", // a full FIFO drops the word: the CPU drains then waits
        "public sample:",
        "    mov isr, null", // empty ISR, so its bit 4 (the jump's top bit) is 0
        "    in y, 2",       // ISR = prev
        "    in pins, 2",    // ISR = prev<<2 | cur (A is bit 0)
        "    mov y, isr",    // Y's low two bits: cur, the next pass's prev
        "    mov pc, isr",   // to table[prev<<2 | cur]
    );
    let sample = assembled.public_defines.sample as u8;
    (assembled.program, sample)
}

/// Instructions that prime a stopped state machine: X = 0, Y = the pins' state now (so
/// the first pass counts nothing), ISR empty. Then it is sent to `sample`.
fn prime_instructions() -> pio::Program<32> {
    pio::pio_asm!(
        "mov x, null",
        "mov isr, null",
        "in pins, 2",
        "mov y, isr",
        "mov isr, null",
    )
    .program
}

macro_rules! start_sm {
    ($installed:expr, $sm:expr, $pin_a:expr, $sample:expr) => {{
        let (mut sm, rx, _tx) = PIOBuilder::from_installed_program($installed)
            .in_pin_base($pin_a)
            .in_shift_direction(ShiftDirection::Left)
            .autopush(false)
            .clock_divisor_fixed_point(1, 0)
            .build($sm);
        for &word in prime_instructions().code.iter() {
            // Always decodes: the words come from the assembler.
            if let Some(instr) = Instruction::decode(word, SideSet::default()) {
                sm.exec_instruction(instr);
            }
        }
        // Start at `sample`, not at the table's first entry (the HAL's choice).
        sm.exec_instruction(Instruction {
            operands: InstructionOperands::JMP {
                condition: JmpCondition::Always,
                address: $sample,
            },
            delay: 0,
            side_set: None,
        });
        (sm.start(), rx)
    }};
}

impl Encoders {
    /// Takes PIO0 and the encoder pins, loads the program, starts SM0..SM2 with counts 0.
    ///
    /// The pins come from `hal::gpio::Pins::new` (`gpio6` ... `gpio11`); they get the
    /// PIO0 function and the pads' weak pull-ups, so an unplugged encoder reads a steady
    /// level instead of a floating one.
    ///
    /// Panics only if the program does not fit PIO0, which cannot happen on a PIO0 just
    /// reset here (28 of 32 slots, at address 0).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        pio0: pac::PIO0,
        resets: &mut pac::RESETS,
        a0: ResetPin<Gpio6>,
        b0: ResetPin<Gpio7>,
        a1: ResetPin<Gpio8>,
        b1: ResetPin<Gpio9>,
        a2: ResetPin<Gpio10>,
        b2: ResetPin<Gpio11>,
    ) -> Self {
        let pins = (
            a0.reconfigure(),
            b0.reconfigure(),
            a1.reconfigure(),
            b1.reconfigure(),
            a2.reconfigure(),
            b2.reconfigure(),
        );
        let (mut pio, sm0, sm1, sm2, _sm3) = pio0.split(resets);
        let (program, sample) = program();
        debug_assert_eq!(program.code.len(), PROGRAM_LENGTH);
        let installed = pio.install(&program).ok().unwrap();
        // One installed program, three state machines: the handle is a plain description
        // of where the code sits, so sharing it is what the HAL's `share` is for.
        // SAFETY: the three SMs run the same code and none uninstalls it.
        let i0 = unsafe { installed.share() };
        let i1 = unsafe { installed.share() };
        let (sm0, rx0) = start_sm!(i0, sm0, PIN_A[0], sample);
        let (sm1, rx1) = start_sm!(i1, sm1, PIN_A[1], sample);
        let (sm2, rx2) = start_sm!(installed, sm2, PIN_A[2], sample);
        Encoders {
            _pio: pio,
            _sms: (sm0, sm1, sm2),
            rx0,
            rx1,
            rx2,
            _pins: pins,
            last: [0; ENCODER_COUNT],
        }
    }

    /// The raw wrapping counters (x4 edges, forward = A leads B), [left, right, spare].
    /// Differences between two reads with `wrapping_sub`, cast to i32, are signed counts.
    /// Takes a few hundred nanoseconds; never blocks on a stopped state machine.
    pub fn counts(&mut self) -> [u32; ENCODER_COUNT] {
        self.last[0] = latest(&mut self.rx0, self.last[0]);
        self.last[1] = latest(&mut self.rx1, self.last[1]);
        self.last[2] = latest(&mut self.rx2, self.last[2]);
        self.last
    }
}

/// Instructions in the decoder program (of PIO0's 32).
pub const PROGRAM_LENGTH: usize = 28;

/// The newest word of `rx` that is certain to have been pushed after this call began:
/// the FIFO holds at most `FIFO_DEPTH` words then, so the (FIFO_DEPTH + 1)th word read
/// is newer. A drain "until empty" would never end: the state machine pushes a word
/// every 8..12 cycles, about as fast as the CPU can read them. If the words stop
/// coming (a stopped state machine) the newest word seen, else `previous`, is returned.
fn latest<SM: hal::pio::ValidStateMachine>(rx: &mut Rx<SM>, previous: u32) -> u32 {
    let mut value = previous;
    let mut words = 0;
    for _ in 0..FRESH_WORD_POLLS {
        if let Some(word) = rx.read() {
            value = word;
            words += 1;
            if words == FIFO_DEPTH + 1 {
                break;
            }
        }
    }
    value
}

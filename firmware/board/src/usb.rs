//! The board's USB identity: the stock MBot firmware's, so that the robot's udev rule
//! (interface 00 "Board CDC 2x" -> /dev/mbot_tty, interface 02 -> /dev/mbot_lcm) and
//! every host program work unchanged (docs/firmware.md, "USB").
//!
//! Two CDC-ACM functions with interface association descriptors: CDC0 on interfaces
//! 0/1 (notify 0x81, bulk 0x02 / 0x82) is the console, CDC1 on interfaces 2/3 (notify
//! 0x84, bulk 0x05 / 0x85) carries the frames.  usb-device numbers endpoints per
//! direction, first free first; the stock layout skips OUT 1, IN 3, OUT 3 and OUT 4,
//! so those numbers are claimed (and never described or used) before each class
//! allocates its own.

use usb_device::bus::{UsbBus, UsbBusAllocator};
use usb_device::endpoint::{EndpointAddress, EndpointType, Out, In};
use usb_device::prelude::*;
use usb_device::UsbDirection;
use usbd_serial::SerialPort;

pub const VID: u16 = 0x2E8A;
pub const PID: u16 = 0x000B;
pub const MANUFACTURER: &str = "Raspberry Pi";
pub const PRODUCT: &str = "Pico";
/// The comm interfaces' string, which the MBot's udev rule matches.
pub const INTERFACE_NAME: &str = "Board CDC 2x";
/// Bulk and EP0 packets: the stock descriptor's 64 bytes.
pub const MAX_PACKET_BYTES: u8 = 64;

/// What the host writes and reads through each port, buffered (a pass's frames are
/// about 300 bytes; the store holds several passes).
pub const RX_STORE_BYTES: usize = 512;
pub const TX_STORE_BYTES: usize = 2048;

pub type Port<'a, B> = SerialPort<'a, B, [u8; RX_STORE_BYTES], [u8; TX_STORE_BYTES]>;

/// Endpoint numbers the stock layout leaves out (see the module comment).
pub struct Placeholders<'a, B: UsbBus> {
    _out1: usb_device::endpoint::Endpoint<'a, B, Out>,
    _in3: usb_device::endpoint::Endpoint<'a, B, In>,
    _out3: usb_device::endpoint::Endpoint<'a, B, Out>,
    _out4: usb_device::endpoint::Endpoint<'a, B, Out>,
}

fn claim<'a, B: UsbBus, D: usb_device::endpoint::EndpointDirection>(
    alloc: &'a UsbBusAllocator<B>,
    index: u8,
    direction: UsbDirection,
) -> usb_device::endpoint::Endpoint<'a, B, D> {
    alloc
        .alloc(Some(EndpointAddress::from_parts(index as usize, direction)), EndpointType::Interrupt, 8, 255)
        .expect("stock endpoint layout")
}

/// The two ports and the device, in the stock order.
pub struct Ports<'a, B: UsbBus> {
    pub console: Port<'a, B>,
    pub frames: Port<'a, B>,
    pub device: UsbDevice<'a, B>,
    _placeholders: Placeholders<'a, B>,
}

pub fn ports<'a, B: UsbBus>(alloc: &'a UsbBusAllocator<B>, serial_number: &'a str) -> Ports<'a, B> {
    let out1 = claim(alloc, 1, UsbDirection::Out);
    let console = SerialPort::new_with_store_and_interface_names(
        alloc, [0; RX_STORE_BYTES], [0; TX_STORE_BYTES], Some(INTERFACE_NAME), None);
    let in3 = claim(alloc, 3, UsbDirection::In);
    let out3 = claim(alloc, 3, UsbDirection::Out);
    let out4 = claim(alloc, 4, UsbDirection::Out);
    let frames = SerialPort::new_with_store_and_interface_names(
        alloc, [0; RX_STORE_BYTES], [0; TX_STORE_BYTES], Some(INTERFACE_NAME), None);
    let device = UsbDeviceBuilder::new(alloc, UsbVidPid(VID, PID))
        .strings(&[StringDescriptors::default()
            .manufacturer(MANUFACTURER)
            .product(PRODUCT)
            .serial_number(serial_number)])
        .expect("one language")
        .max_packet_size_0(MAX_PACKET_BYTES)
        .expect("64 is a valid EP0 size")
        .composite_with_iads()
        .build();
    Ports { console, frames, device, _placeholders: Placeholders { _out1: out1, _in3: in3, _out3: out3, _out4: out4 } }
}

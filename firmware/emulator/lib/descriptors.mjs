// Parses the USB descriptors the image returns (USB 2.0 ch. 9, the IAD ECN, and
// CDC 1.2's functional descriptors) into plain objects, field by field, so the
// tests can compare them with the stock board's layout.

export const DESC_DEVICE = 1;
export const DESC_CONFIGURATION = 2;
export const DESC_STRING = 3;
export const DESC_INTERFACE = 4;
export const DESC_ENDPOINT = 5;
export const DESC_IAD = 11;
export const DESC_CS_INTERFACE = 0x24;

const u16 = (b, i) => b[i] | (b[i + 1] << 8);

export function parseDeviceDescriptor(b) {
  if (b.length < 18 || b[1] !== DESC_DEVICE) {
    throw new Error(`bad device descriptor (${b.length} bytes, type ${b[1]})`);
  }
  return {
    bLength: b[0],
    bcdUSB: u16(b, 2),
    bDeviceClass: b[4],
    bDeviceSubClass: b[5],
    bDeviceProtocol: b[6],
    bMaxPacketSize0: b[7],
    idVendor: u16(b, 8),
    idProduct: u16(b, 10),
    bcdDevice: u16(b, 12),
    iManufacturer: b[14],
    iProduct: b[15],
    iSerialNumber: b[16],
    bNumConfigurations: b[17],
  };
}

/** A configuration descriptor with everything that follows it, as one tree. */
export function parseConfiguration(b) {
  if (b.length < 9 || b[1] !== DESC_CONFIGURATION) {
    throw new Error(`bad configuration descriptor (${b.length} bytes, type ${b[1]})`);
  }
  const config = {
    wTotalLength: u16(b, 2),
    bNumInterfaces: b[4],
    bConfigurationValue: b[5],
    iConfiguration: b[6],
    bmAttributes: b[7],
    bMaxPower: b[8],
    associations: [],
    interfaces: [],
    unknown: [],
  };
  let iface = null;
  for (let i = b[0]; i < b.length; ) {
    const len = b[i];
    if (len < 2 || i + len > b.length) throw new Error(`truncated descriptor at offset ${i}`);
    const type = b[i + 1];
    const d = b.subarray(i, i + len);
    if (type === DESC_IAD && len >= 8) {
      config.associations.push({
        bFirstInterface: d[2],
        bInterfaceCount: d[3],
        bFunctionClass: d[4],
        bFunctionSubClass: d[5],
        bFunctionProtocol: d[6],
        iFunction: d[7],
      });
    } else if (type === DESC_INTERFACE && len >= 9) {
      iface = {
        bInterfaceNumber: d[2],
        bAlternateSetting: d[3],
        bNumEndpoints: d[4],
        bInterfaceClass: d[5],
        bInterfaceSubClass: d[6],
        bInterfaceProtocol: d[7],
        iInterface: d[8],
        functional: [],
        endpoints: [],
      };
      config.interfaces.push(iface);
    } else if (type === DESC_ENDPOINT && len >= 7 && iface) {
      iface.endpoints.push({
        bEndpointAddress: d[2],
        bmAttributes: d[3],
        wMaxPacketSize: u16(d, 4),
        bInterval: d[6],
      });
    } else if (type === DESC_CS_INTERFACE && iface) {
      iface.functional.push({ bDescriptorSubtype: d[2], bytes: Array.from(d.subarray(3)) });
    } else {
      config.unknown.push({ type, bytes: Array.from(d) });
    }
    i += len;
  }
  return config;
}

export function parseString(b) {
  if (b.length < 2 || b[1] !== DESC_STRING) throw new Error('bad string descriptor');
  const len = Math.min(b[0], b.length);
  let s = '';
  for (let i = 2; i + 1 < len; i += 2) s += String.fromCharCode(u16(b, i));
  return s;
}

export function parseLangIds(b) {
  const ids = [];
  for (let i = 2; i + 1 < Math.min(b[0], b.length); i += 2) ids.push(u16(b, i));
  return ids;
}

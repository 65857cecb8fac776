// Xsens hardware attached over USB, found through libusb: the Xsens vendor id 0x2639 and the FTDI
// product ids 0xD388..0xD38F that Xsens' older cables use, with the serial port (sysfs) each has.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "emotion/status.h"

namespace emotion::agent {

struct UsbDevice {
  std::uint16_t vendor = 0, product = 0;
  int bus = 0, address = 0;
  std::string port_path;  // "1-2.3": the sysfs name
  std::string model;      // "MTi-100 series", "Xsens USB converter (FTDI)", ...
  std::string tty;        // "/dev/ttyUSB0", or "" when no driver has bound one
};

// Whether a vendor/product pair is Xsens hardware, and what it is.
bool IsXsensUsb(std::uint16_t vendor, std::uint16_t product, std::string* model = nullptr);

// Lists attached Xsens devices.
Result<std::vector<UsbDevice>> ListXsensDevices();

// Reports arrivals and departures until `stop` is set, through libusb's hot-plug callbacks where
// the platform supports them (Unsupported otherwise).
Status WatchXsensDevices(const std::function<void(const UsbDevice&, bool arrived)>& on_change,
                         const std::atomic<bool>& stop);

}  // namespace emotion::agent

#include "capture-agent/sources/xsens/usb_devices.h"

#include <libusb.h>

#include <filesystem>

namespace emotion::agent {
namespace fs = std::filesystem;

bool IsXsensUsb(std::uint16_t vendor, std::uint16_t product, std::string* model) {
  std::string m;
  if (vendor == 0x2639) {
    if (product >= 0x0001 && product <= 0x0003)
      m = "MTi-10 series";
    else if (product >= 0x0011 && product <= 0x0013)
      m = "MTi-100 series";
    else if (product == 0x0017)
      m = "MTi-G-700";
    else if (product == 0x0101)
      m = "Awinda Station";
    else if (product == 0x0102)
      m = "Awinda Dongle";
    else if (product == 0x0200)
      m = "MTw";
    else if (product == 0x0300)
      m = "MT development board";
    else if (product == 0x0301)
      m = "MTi USB converter";
    else if (product == 0xD00D)
      m = "Xsens USB-serial converter";
    else
      m = "Xsens device";
  } else if (vendor == 0x0403 && product >= 0xD388 && product <= 0xD38F) {
    m = "Xsens USB converter (FTDI)";
  } else {
    return false;
  }
  if (model) *model = m;
  return true;
}

namespace {

// The tty of a USB device: /sys/bus/usb/devices/<port>:<config>.<interface>/ttyUSB* (or
// tty/ttyACM*).
std::string TtyFor(const std::string& port_path) {
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator("/sys/bus/usb/devices", ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(port_path + ":", 0) != 0) continue;
    for (const auto& sub : fs::directory_iterator(entry.path(), ec)) {
      const std::string s = sub.path().filename().string();
      if (s.rfind("ttyUSB", 0) == 0) return "/dev/" + s;
      if (s == "tty") {
        for (const auto& t : fs::directory_iterator(sub.path(), ec))
          return "/dev/" + t.path().filename().string();
      }
    }
  }
  return "";
}

UsbDevice Describe(libusb_device* dev, const libusb_device_descriptor& d) {
  UsbDevice u;
  u.vendor = d.idVendor;
  u.product = d.idProduct;
  u.bus = libusb_get_bus_number(dev);
  u.address = libusb_get_device_address(dev);
  std::uint8_t ports[8];
  const int n = libusb_get_port_numbers(dev, ports, 8);
  u.port_path = std::to_string(u.bus) + "-";
  for (int i = 0; i < n; ++i) u.port_path += (i ? "." : "") + std::to_string(ports[i]);
  IsXsensUsb(u.vendor, u.product, &u.model);
  u.tty = TtyFor(u.port_path);
  return u;
}

struct Context {
  libusb_context* ctx = nullptr;
  ~Context() {
    if (ctx) libusb_exit(ctx);
  }
};

}  // namespace

Result<std::vector<UsbDevice>> ListXsensDevices() {
  Context c;
  if (int r = libusb_init(&c.ctx); r != 0)
    return Status::Io(std::string("libusb: ") + libusb_error_name(r));
  libusb_device** list = nullptr;
  const ssize_t n = libusb_get_device_list(c.ctx, &list);
  if (n < 0) return Status::Io(std::string("libusb: ") + libusb_error_name(static_cast<int>(n)));
  std::vector<UsbDevice> out;
  for (ssize_t i = 0; i < n; ++i) {
    libusb_device_descriptor d;
    if (libusb_get_device_descriptor(list[i], &d) != 0) continue;
    if (IsXsensUsb(d.idVendor, d.idProduct)) out.push_back(Describe(list[i], d));
  }
  libusb_free_device_list(list, 1);
  return out;
}

Status WatchXsensDevices(const std::function<void(const UsbDevice&, bool arrived)>& on_change,
                         const std::atomic<bool>& stop) {
  Context c;
  if (int r = libusb_init(&c.ctx); r != 0)
    return Status::Io(std::string("libusb: ") + libusb_error_name(r));
  if (!libusb_has_capability(LIBUSB_CAP_HAS_HOTPLUG)) {
    return Status::Unsupported("libusb has no hot-plug support on this system");
  }
  using Callback = std::function<void(const UsbDevice&, bool)>;
  auto hook = [](libusb_context*, libusb_device* dev, libusb_hotplug_event event,
                 void* user) -> int {
    libusb_device_descriptor d;
    if (libusb_get_device_descriptor(dev, &d) == 0 && IsXsensUsb(d.idVendor, d.idProduct)) {
      (*static_cast<const Callback*>(user))(Describe(dev, d),
                                            event == LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED);
    }
    return 0;
  };
  libusb_hotplug_callback_handle handle;
  const int r = libusb_hotplug_register_callback(
      c.ctx,
      static_cast<libusb_hotplug_event>(LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED |
                                        LIBUSB_HOTPLUG_EVENT_DEVICE_LEFT),
      LIBUSB_HOTPLUG_NO_FLAGS, LIBUSB_HOTPLUG_MATCH_ANY, LIBUSB_HOTPLUG_MATCH_ANY,
      LIBUSB_HOTPLUG_MATCH_ANY, hook, const_cast<Callback*>(&on_change), &handle);
  if (r != 0) return Status::Io(std::string("libusb hot-plug: ") + libusb_error_name(r));
  while (!stop) {
    timeval tv{0, 200000};
    libusb_handle_events_timeout_completed(c.ctx, &tv, nullptr);
  }
  libusb_hotplug_deregister_callback(c.ctx, handle);
  return Status::Ok();
}

}  // namespace emotion::agent

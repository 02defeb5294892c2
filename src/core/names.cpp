#include <clrt/names.h>

#include <cctype>

namespace clrt {

namespace {

/// "a, b or c" of names.
std::string alternatives(const std::vector<std::string>& names) {
  std::string s;
  for (size_t i = 0; i < names.size(); ++i) s += (i == 0 ? "" : i + 1 == names.size() ? " or " : ", ") + names[i];
  return s;
}

/// The value named `name`, or Error(argument, "'NAME' is not a, b or c").
template <typename E>
E parse(const std::string& name, const std::string& argument, std::initializer_list<E> values, const char* (*name_of)(E)) {
  std::vector<std::string> names;
  for (E v : values) {
    if (name == name_of(v)) return v;
    names.push_back(name_of(v));
  }
  throw Error(argument, "'" + name + "' is not " + alternatives(names));
}

template <typename E>
std::vector<std::string> names_of(std::initializer_list<E> values, const char* (*name_of)(E)) {
  std::vector<std::string> names;
  for (E v : values) names.push_back(name_of(v));
  return names;
}

constexpr std::initializer_list<Layout> kLayouts = {Layout::binary, Layout::wide, Layout::compressed};
constexpr std::initializer_list<Packets> kPackets = {Packets::automatic, Packets::on, Packets::off};
constexpr std::initializer_list<BuildQuality> kQualities = {BuildQuality::fast, BuildQuality::medium, BuildQuality::high};
constexpr std::initializer_list<TlasBuilder> kTlasBuilders = {TlasBuilder::binned_sah, TlasBuilder::ploc};

/// A run of 1 to 9 digits at s[at], advancing at.
bool digits(const std::string& s, size_t& at, int& value) {
  size_t begin = at;
  while (at < s.size() && at - begin < 10 && std::isdigit(static_cast<unsigned char>(s[at]))) ++at;
  if (at == begin || at - begin > 9) return false;
  value = std::stoi(s.substr(begin, at - begin));
  return true;
}

}  // namespace

const char* layout_name(Layout l) {
  return l == Layout::compressed ? "compressed" : l == Layout::wide ? "wide" : "binary";
}
std::vector<std::string> layout_names() { return names_of(kLayouts, layout_name); }
Layout parse_layout(const std::string& name, const std::string& argument) {
  return parse(name, argument, kLayouts, layout_name);
}

const char* packets_name(Packets p) { return p == Packets::on ? "on" : p == Packets::off ? "off" : "auto"; }
std::vector<std::string> packets_names() { return names_of(kPackets, packets_name); }
uint32_t parse_mask(const std::string& text, const std::string& argument) {
  const bool hex = text.size() > 2 && text[0] == '0' && (text[1] == 'x' || text[1] == 'X');
  const std::string digits = hex ? text.substr(2) : text;
  const char* ok = hex ? "0123456789abcdefABCDEF" : "0123456789";
  const unsigned long long value =
      !digits.empty() && digits.size() <= (hex ? 8u : 10u) && digits.find_first_not_of(ok) == std::string::npos
          ? std::stoull(digits, nullptr, hex ? 16 : 10)
          : ~0ull;
  if (value > 0xFFFFFFFFull)
    throw Error(argument, "'" + text + "' is not a mask: an integer in 0..4294967295 or a hex string such as 0xff");
  return uint32_t(value);
}

Packets parse_packets(const std::string& name, const std::string& argument) {
  return parse(name, argument, kPackets, packets_name);
}

const char* default_layout_reason() {
  return "auto: the wide layout traced faster than the binary one on the host and on PoCL for every "
         "anchor scene and ray kind (clrt bench, README)";
}

const char* quality_name(BuildQuality q) {
  return q == BuildQuality::fast ? "fast" : q == BuildQuality::high ? "high" : "medium";
}
std::vector<std::string> quality_names() { return names_of(kQualities, quality_name); }
BuildQuality parse_quality(const std::string& name, const std::string& argument) {
  return parse(name, argument, kQualities, quality_name);
}

const char* tlas_builder_name(TlasBuilder b) { return b == TlasBuilder::ploc ? "ploc" : "sah"; }
std::vector<std::string> tlas_builder_names() { return names_of(kTlasBuilders, tlas_builder_name); }
TlasBuilder parse_tlas_builder(const std::string& name, const std::string& argument) {
  return parse(name, argument, kTlasBuilders, tlas_builder_name);
}

const char* device_spec_forms() { return "host, host:double, auto, cl or cl:P:D"; }

std::string device_spec_name(const DeviceSpec& d) {
  switch (d.kind) {
    case DeviceSpec::Kind::host: return "host";
    case DeviceSpec::Kind::host_double: return "host:double";
    case DeviceSpec::Kind::automatic: return "auto";
    case DeviceSpec::Kind::best_cl: return "cl";
    case DeviceSpec::Kind::indexed: break;
  }
  return "cl:" + std::to_string(d.platform) + ":" + std::to_string(d.device);
}

DeviceSpec parse_device_spec(const std::string& s, const std::string& argument) {
  DeviceSpec d;
  if (s == "host") d.kind = DeviceSpec::Kind::host;
  else if (s == "host:double") d.kind = DeviceSpec::Kind::host_double;
  else if (s == "auto") d.kind = DeviceSpec::Kind::automatic;
  else if (s == "cl") d.kind = DeviceSpec::Kind::best_cl;
  else {
    size_t at = 3;
    d.kind = DeviceSpec::Kind::indexed;
    if (s.rfind("cl:", 0) != 0 || !digits(s, at, d.platform) || at >= s.size() || s[at++] != ':' ||
        !digits(s, at, d.device) || at != s.size())
      throw Error(argument, "'" + s + "' is not " + device_spec_forms());
  }
  return d;
}

}  // namespace clrt

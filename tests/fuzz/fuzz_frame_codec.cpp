// Fuzz target for the frame codec (protocol/frame_codec.hpp) with the project's DBC
// (config/excavator.dbc, read once at start-up: FUZZ_DBC=path overrides it). The input is a
// program: byte 0 chooses the E2E config (max_delta_counter: b % 16 for b < 0x80, else b - 8,
// 120..247, around P05's ahead window of 127), then each op builds a frame or a message:
//   0..3  an arbitrary frame: a message's id (or any id), flags toggled, the DBC's length or any
//         0..255, payload from the input, optionally a correct CRC for the message's E2E profile
//   4     an in-sequence frame of a message: the DBC's id, flags and length, payload from the
//         input (optionally every signal out of range set to 0), the counter a step from the
//         receiver's last (P01: mostly 1, else 0..14 or 15; P05: mostly 1, else 0..15 or any
//         step 0..255 from one more byte), a correct CRC (mostly accepted)
//   5     reset_e2e on the receivers
//   6     encode a message from values the input chooses (in range, at the edges, beyond, NaN)
//   7     encode an encoder message with any joint (0..2 and beyond)
// Every decoded frame and every encode is checked against the header's rules (codec_model.hpp):
// reject order, out.kind, nothing read beyond len, values and ranges, re-encoding, the E2E
// counter state machine over the whole sequence.
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>
#include <string>

#include "tests/fuzz/codec_model.hpp"

namespace {

using namespace exc::fuzz;
using exc::protocol::Dbc;
using exc::protocol::E2eConfig;

struct Reader {
  const std::uint8_t* p;
  std::size_t n, i = 0;
  bool done() const { return i >= n; }
  std::uint8_t u8() { return i < n ? p[i++] : 0; }
  std::uint32_t u32() {
    std::uint32_t v = 0;
    for (int k = 0; k < 4; ++k) v |= static_cast<std::uint32_t>(u8()) << (8 * k);
    return v;
  }
  double f64() {
    std::uint64_t v = 0;
    for (int k = 0; k < 8; ++k) v |= static_cast<std::uint64_t>(u8()) << (8 * k);
    double d;
    std::memcpy(&d, &v, sizeof d);
    return d;
  }
};

const Dbc& project_dbc() {
  static const Dbc dbc = [] {
    const char* env = std::getenv("FUZZ_DBC");
    const std::string path = env != nullptr ? env : std::string(EXC_SOURCE_DIR) + "/config/excavator.dbc";
    try {
      Dbc d = exc::protocol::load_dbc(path);
      exc::protocol::FrameCodec probe(d);  // must bind, or there is nothing to fuzz
      return d;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "fuzz_frame_codec: the DBC does not load or bind: %s\n", e.what());
      std::exit(2);
    }
  }();
  return dbc;
}

// A value for a field: the input picks a class (edges of the DBC's range, half a step beyond,
// in between, special doubles, arbitrary bits), then, for integer members, one the type holds.
double pick_value(Reader& r, const SignalDef& s, const Field& f) {
  const std::uint8_t c = r.u8();
  const double h = half_step(s);
  double v = 0;
  switch (c % 16) {
    case 0: v = s.min; break;
    case 1: v = s.max; break;
    case 2: v = s.min - h * 0.999; break;
    case 3: v = s.max + h * 0.999; break;
    case 4: v = s.min - h * 1.001 - 1e-300; break;
    case 5: v = s.max + h * 1.001 + 1e-300; break;
    case 6: v = s.min + (s.max - s.min) * (r.u8() / 255.0); break;
    case 7: v = std::numeric_limits<double>::quiet_NaN(); break;
    case 8: v = (c & 0x10) ? std::numeric_limits<double>::infinity() : -std::numeric_limits<double>::infinity(); break;
    case 9: v = r.f64(); break;
    case 10: v = (c & 0x10) ? 1e300 : -1e300; break;
    case 11: v = static_cast<double>(r.u32()); break;
    case 12: v = static_cast<double>(static_cast<std::int32_t>(r.u32())); break;
    case 13: v = s.offset + s.factor * std::round((s.min - s.offset) / s.factor + (r.u8() - 128)); break;
    case 14: v = -0.0; break;
    default: v = r.u8(); break;
  }
  if (f.type == Type::kDouble) return v;
  // Integer members: what the type can hold (the encoder cannot be given anything else).
  if (!std::isfinite(v)) v = 0;
  v = std::round(std::clamp(v, type_min(f.type), type_max(f.type)));
  return v;
}

void run(const std::uint8_t* data, std::size_t size) {
  const Dbc& dbc = project_dbc();
  Reader r{data, size};
  E2eConfig e2e;
  const std::uint8_t cfg = r.u8();
  e2e.max_delta_counter = static_cast<std::uint8_t>(cfg < 0x80 ? cfg % 16 : cfg - 8);  // 0 (no step accepted) .. 247
  CodecChecker c(dbc, e2e, /*strict=*/true);
  int ops = 0;
  while (!r.done() && ops++ < 4096) {
    const std::uint8_t op = r.u8();
    switch (op % 8) {
      case 0:
      case 1:
      case 2:
      case 3: {  // an arbitrary frame
        const std::uint8_t sel = r.u8(), fl = r.u8();
        Frame f;
        const MessageDef* d = nullptr;
        if (sel % 10 < 9) {
          d = &c.def(static_cast<MessageKind>(sel % 10));
          f.id = d->id;
          f.flags = dbc_flags(*d);
        } else {
          f.id = r.u32();
          if (!(sel & 0x80)) f.id &= (sel & 0x40) ? 0x1FFFFFFFu : 0x7FFu;
          if (sel & 0x20) f.flags |= exc::protocol::kFrameExtended;
          if (sel & 0x10) f.flags |= exc::protocol::kFrameFd;
          d = dbc.find_id(f.id, (f.flags & exc::protocol::kFrameExtended) != 0);
        }
        f.flags ^= static_cast<std::uint8_t>(fl & 0x3F);  // ext, fd, brs, esi, rtr, error
        f.len = (fl & 0x80) ? r.u8() : (d != nullptr ? d->size : 8);
        const std::size_t n = std::min<std::size_t>(f.len, 64);
        for (std::size_t i = 0; i < n; ++i) f.data[i] = r.u8();
        for (std::size_t i = n; i < 64; ++i) f.data[i] = static_cast<std::uint8_t>(0x5A + 37 * i + sel);
        if ((fl & 0x40) && d != nullptr) ref_protect(*d, f.data.data(), n);
        c.feed(f);
        break;
      }
      case 4: {  // an in-sequence frame
        const std::uint8_t sel = r.u8(), step = r.u8();
        const auto k = static_cast<MessageKind>(sel % 9);
        const MessageDef& d = c.def(k);
        Frame f;
        f.id = d.id;
        f.flags = dbc_flags(d);
        f.len = d.size;
        for (std::size_t i = header_bytes(d) - 1; i < d.size; ++i) f.data[i] = r.u8();
        // mostly the next counter; sometimes a repeat, a skip, P01's 15 or (P05) any step
        const unsigned mod = counter_modulus(d);
        unsigned ctr = 0;
        if (!is_p05(d)) {
          const unsigned delta = (step & 0xF0) ? 1u : (step & 0x0Fu);
          ctr = delta == 15 ? 15u : (c.rx_last(k) + delta) % mod;
        } else {
          const unsigned delta = (step & 0x80) ? r.u8() : (step & 0xF0) ? 1u : (step & 0x0Fu);
          ctr = (c.rx_last(k) + delta) % mod;
        }
        ref_set_counter(d, f.data.data(), ctr);
        // every own signal the DBC's range refuses set to raw 0 (in range for every signal of the
        // project's DBC): mostly accepted, so that the counter sequence goes on
        if (sel & 0x80)
          for (const SignalDef& s : d.signals)
            if (s.name != "CRC" && s.name != "AliveCounter" && !raw_accepted(s, ref_raw(s, f.data.data())))
              ref_put_bits(f.data.data(), s.start_bit, s.length, 0);
        ref_protect(d, f.data.data(), f.len);
        c.feed(f);
        break;
      }
      case 5:
        c.reset_e2e();
        break;
      case 6: {  // encode a message
        const auto k = static_cast<MessageKind>(r.u8() % 9);
        const MessageFields& mf = message_fields()[static_cast<std::size_t>(k)];
        Decoded v;
        for (std::size_t i = 0; i < mf.n; ++i) {
          const SignalDef* s = c.def(k).find(mf.f[i].signal);
          mf.f[i].set(v, pick_value(r, *s, mf.f[i]));
        }
        c.encode_and_check(k, v);
        break;
      }
      default: {  // an encoder message with any joint
        const int joint = r.u8() % 5;
        Decoded v;
        const MessageDef& d = c.def(MessageKind::kEncBoom);
        const MessageFields& mf = message_fields()[static_cast<std::size_t>(MessageKind::kEncBoom)];
        for (std::size_t i = 0; i < mf.n; ++i) mf.f[i].set(v, pick_value(r, *d.find(mf.f[i].signal), mf.f[i]));
        c.encode_and_check(MessageKind::kEncBoom, v, joint);
        break;
      }
    }
  }
}

}  // namespace

// The DBC before the first input: a DBC that does not load is no finding (libFuzzer takes an
// exit during an input for one).
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  project_dbc();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  g_input = {"fuzz_frame_codec", data, size};
  run(data, size);
  return 0;
}

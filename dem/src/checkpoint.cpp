// Checkpoint files (checkpoint.hpp).
#include "checkpoint.hpp"

#include <cstring>
#include <fstream>
#include <iterator>

#include "granwave/core/atomic_file.hpp"
#include "granwave/core/checksum.hpp"
#include "granwave/core/errors.hpp"

namespace granwave::dem {

namespace {
constexpr const char* kMagic = "granwave-checkpoint 3";
}  // namespace

void write_checkpoint(const std::filesystem::path& file, const Checkpoint& c) {
  std::string s;
  auto put = [&](const void* p, std::size_t n) { s.append(static_cast<const char*>(p), n); };
  const std::uint64_t len = c.case_text.size(), n = c.st.x.size();
  put(&len, sizeof len);
  s += c.case_text;
  put(&c.step, sizeof c.step);
  put(&c.time, sizeof c.time);
  put(&c.windows, sizeof c.windows);
  put(&c.frames_crc, sizeof c.frames_crc);
  put(&c.st.rebuilds, sizeof c.st.rebuilds);
  put(&c.st.contact_events, sizeof c.st.contact_events);
  put(&n, sizeof n);
  const auto& t = c.st;
  for (const auto* v : {&t.x, &t.z, &t.vx, &t.vz, &t.w, &t.fx, &t.fz, &t.tq, &t.xb, &t.zb}) put(v->data(), v->size() * sizeof(double));
  const std::uint64_t payload = s.size();
  const std::uint32_t crc = crc32(s.data(), s.size());
  put(&payload, sizeof payload);
  put(&crc, sizeof crc);
  write_file_atomic(file, std::string(kMagic) + "\n" + s);
}

Checkpoint read_checkpoint(const std::filesystem::path& file) {
  const std::string where = file.string();
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError({{where, "", "", "no checkpoint to resume from (run without --resume)"}});
  std::string magic;
  std::getline(in, magic);
  if (magic != kMagic)
    throw InputError({{where, "", magic.substr(0, 40), "not a checkpoint of this granwave (first line must be '" +
                                                            std::string(kMagic) + "'); run without --resume"}});
  const std::string all((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  constexpr std::size_t kTrailer = sizeof(std::uint64_t) + sizeof(std::uint32_t);
  auto corrupt = [&](const std::string& why) { return InputError({{where, "", "", why + "; run without --resume"}}); };
  if (all.size() < kTrailer) throw corrupt("truncated checkpoint (no trailer)");
  std::uint64_t payload = 0;
  std::uint32_t crc = 0;
  std::memcpy(&payload, all.data() + all.size() - kTrailer, sizeof payload);
  std::memcpy(&crc, all.data() + all.size() - sizeof crc, sizeof crc);
  if (payload != all.size() - kTrailer)
    throw corrupt("truncated or corrupt checkpoint: its trailer gives " + std::to_string(payload) + " bytes, the file holds " +
                  std::to_string(all.size() - kTrailer));
  if (crc != crc32(all.data(), payload)) throw corrupt("corrupt checkpoint: its CRC-32 does not match its contents");
  // The payload, its counts bounded by its own length.
  std::size_t off = 0;
  auto get = [&](void* dst, std::size_t n) {
    if (n > payload - off) throw corrupt("corrupt checkpoint: a count exceeds the file");
    std::memcpy(dst, all.data() + off, n);
    off += n;
  };
  Checkpoint c;
  std::uint64_t len = 0, n = 0;
  get(&len, sizeof len);
  if (len > payload - off) throw corrupt("corrupt checkpoint: the case text's length exceeds the file");
  c.case_text.assign(all.data() + off, len);
  off += len;
  get(&c.step, sizeof c.step);
  get(&c.time, sizeof c.time);
  get(&c.windows, sizeof c.windows);
  get(&c.frames_crc, sizeof c.frames_crc);
  get(&c.st.rebuilds, sizeof c.st.rebuilds);
  get(&c.st.contact_events, sizeof c.st.contact_events);
  get(&n, sizeof n);
  if (n != (payload - off) / (10 * sizeof(double)) || (payload - off) % (10 * sizeof(double)) != 0)
    throw corrupt("corrupt checkpoint: its particle count " + std::to_string(n) + " is not what the file holds");
  auto& t = c.st;
  for (auto* v : {&t.x, &t.z, &t.vx, &t.vz, &t.w, &t.fx, &t.fz, &t.tq, &t.xb, &t.zb}) {
    v->resize(n);
    get(v->data(), n * sizeof(double));
  }
  if (c.step < 0 || c.windows < 0 || !(c.time >= 0) || c.st.rebuilds < 0 || c.st.contact_events < 0)
    throw corrupt("corrupt checkpoint: a negative step, window count, time or count");
  return c;
}

bool same_case(const std::string& a, const std::string& b) {
  const auto ia = a.find('['), ib = b.find('[');
  if (ia == std::string::npos || ib == std::string::npos) return a == b;
  return a.compare(ia, std::string::npos, b, ib, std::string::npos) == 0;
}

}  // namespace granwave::dem

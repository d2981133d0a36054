// Checkpoint files (checkpoint.hpp).
#include "checkpoint.hpp"

#include <fstream>

#include "granwave/core/atomic_file.hpp"
#include "granwave/core/errors.hpp"

namespace granwave::dem {

// checkpoint.bin: "granwave-checkpoint 2\n", the case text's length and text, step, time,
// windows, particle count, then the ten arrays (doubles, in particle-id order).
void write_checkpoint(const std::filesystem::path& file, const Checkpoint& c) {
  std::string s = "granwave-checkpoint 2\n";
  auto put = [&](const void* p, std::size_t n) { s.append(static_cast<const char*>(p), n); };
  const std::uint64_t len = c.case_text.size(), n = c.st.x.size();
  put(&len, sizeof len);
  s += c.case_text;
  put(&c.step, sizeof c.step);
  put(&c.time, sizeof c.time);
  put(&c.windows, sizeof c.windows);
  put(&n, sizeof n);
  const auto& t = c.st;
  for (const auto* v : {&t.x, &t.z, &t.vx, &t.vz, &t.w, &t.fx, &t.fz, &t.tq, &t.xb, &t.zb}) put(v->data(), v->size() * sizeof(double));
  write_file_atomic(file, s);
}

Checkpoint read_checkpoint(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError({{file.string(), "", "", "no checkpoint to resume from (run without --resume)"}});
  std::string magic;
  std::getline(in, magic);
  if (magic != "granwave-checkpoint 2") throw InputError({{file.string(), "", "", "not a granwave checkpoint"}});
  Checkpoint c;
  std::uint64_t len = 0, n = 0;
  in.read(reinterpret_cast<char*>(&len), sizeof len);
  if (!in || len > (std::uint64_t{1} << 24)) throw InputError({{file.string(), "", "", "truncated or corrupt checkpoint"}});
  c.case_text.resize(len);
  in.read(c.case_text.data(), static_cast<std::streamsize>(len));
  in.read(reinterpret_cast<char*>(&c.step), sizeof c.step);
  in.read(reinterpret_cast<char*>(&c.time), sizeof c.time);
  in.read(reinterpret_cast<char*>(&c.windows), sizeof c.windows);
  in.read(reinterpret_cast<char*>(&n), sizeof n);
  auto& t = c.st;
  for (auto* v : {&t.x, &t.z, &t.vx, &t.vz, &t.w, &t.fx, &t.fz, &t.tq, &t.xb, &t.zb}) {
    v->resize(n);
    in.read(reinterpret_cast<char*>(v->data()), static_cast<std::streamsize>(n * sizeof(double)));
  }
  if (!in) throw InputError({{file.string(), "", "", "truncated checkpoint"}});
  return c;
}

bool same_case(const std::string& a, const std::string& b) {
  const auto ia = a.find('['), ib = b.find('[');
  if (ia == std::string::npos || ib == std::string::npos) return a == b;
  return a.compare(ia, std::string::npos, b, ib, std::string::npos) == 0;
}

}  // namespace granwave::dem

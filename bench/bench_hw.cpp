// Decoding cost of the Weiss protocols (lib/graspml/hw): a DSACON32m frame of
// the WRT-102 (2 x 14x6 texels) through the packet parser and the frame
// decoder, raw and RLE, and the CRC alone. The controller sends at most a
// few hundred frames per second, so anything far below a millisecond per
// frame leaves the serial line, not the decoder, as the limit.
//   build/bench/bench_hw
#include <benchmark/benchmark.h>

#include "graspml/hw/dsa_protocol.hpp"
#include "graspml/hw/weiss_protocol.hpp"
#include "graspml/util/rng.hpp"

using namespace graspml;
using namespace graspml::hw;

namespace {

dsa::Frame contact_frame(std::size_t cells) {
  util::Rng rng(3);
  dsa::Frame f;
  f.timestamp = 12345;
  for (std::size_t i = 0; i < cells; ++i)
    f.texels.push_back(i % 84 > 20 && i % 84 < 50 ? static_cast<std::uint16_t>(rng.below(4096)) : 0);
  return f;
}

void BM_DsaFrameDecode(benchmark::State& state) {
  const bool rle = state.range(0) != 0;
  const std::size_t cells = 2 * 14 * 6;
  auto bytes = encode_packet(Framing::Dsa, dsa::kFullFrame, dsa::encode_frame(contact_frame(cells), rle));
  PacketParser parser(Framing::Dsa);
  for (auto _ : state) {
    parser.feed(bytes);
    auto p = parser.next();
    auto f = dsa::decode_frame(p->payload, cells);
    benchmark::DoNotOptimize(f.texels.data());
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * bytes.size()));
  state.SetLabel(rle ? "rle" : "raw");
}
BENCHMARK(BM_DsaFrameDecode)->Arg(0)->Arg(1);

void BM_WeissCrc(benchmark::State& state) {
  std::vector<std::uint8_t> b(static_cast<std::size_t>(state.range(0)), 0x5A);
  for (auto _ : state) benchmark::DoNotOptimize(weiss_crc16(b));
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * b.size()));
}
BENCHMARK(BM_WeissCrc)->Arg(341);

}  // namespace

BENCHMARK_MAIN();

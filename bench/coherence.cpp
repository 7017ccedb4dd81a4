// What sharing the bodies' arrays between threads costs on this machine (a benchmark, not a test).
// The step's two kinds of pass over per-body data, on a model of the paper drum's sizes: a contact
// pass that reads two bodies' motions (80 bytes each, as FusedLaw::Motion) per contact, and a
// body pass that writes every body's motion (the integrator). Five ways to give the work to two
// threads:
//   shared      - contacts over all bodies at random (the loop today: container order, ids
//                 spatially mixed), bodies in chunks of 256 ids per thread (the integrator today);
//   first-owned - each thread's contacts have their first body among its own (chunks of 256 ids),
//                 the second anywhere (contacts assigned by id1, ids left as they are);
//   region      - each thread's bodies are one contiguous half of the array and its contacts lie
//                 within it (bodies stored by region, as LIGGGHTS' ranks keep their atoms);
//   mixed-owned - each body owned by a thread at random (a region of the bed, ids spatially
//                 mixed) and each thread's contacts within its own bodies, the motions where
//                 they are (80 bytes: a cache line may hold two owners' bodies);
//   mixed-padded - the same with each motion on lines of its own (128 bytes): what ownership
//                 without renumbering the bodies could give.
// And the round trip of one cache line between the two CPUs (a flag handed back and forth).
// Build: cmake target bench_coherence. Run: build/bench_coherence [--steps N] [--bodies N]
// [--contacts N]; it prints one line per layout and thread count, then one JSON line.
#include <omp.h>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace {

struct Motion {
	double pos[3], vel[3], angVel[3], inertia;
};
static_assert(sizeof(Motion) == 80, "as FusedLaw::Motion");

using Clock = std::chrono::steady_clock;
double seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

struct Timing {
	double contactUs, bodyUs; // per step
};

struct alignas(128) PaddedMotion : Motion {}; // (128: the pair of lines the adjacent-line prefetcher fetches)
static_assert(sizeof(PaddedMotion) == 128, "two lines of its own");

enum class Layout { Shared, FirstOwned, Region, MixedOwned, MixedPadded };
const char* name(Layout l)
{
	switch (l) {
		case Layout::Shared: return "shared";
		case Layout::FirstOwned: return "first-owned";
		case Layout::Region: return "region";
		case Layout::MixedOwned: return "mixed-owned";
		case Layout::MixedPadded: return "mixed-padded";
	}
	return "?";
}
bool mixed(Layout l) { return l == Layout::MixedOwned || l == Layout::MixedPadded; }

// The owner of each body and each thread's contacts (pairs of body indices), for two owners.
struct Work {
	std::vector<int>                              owner;
	std::vector<std::vector<int>>                 owned;
	std::vector<std::vector<std::pair<int, int>>> pairs;
};

Work makeWork(Layout layout, int bodies, int contacts)
{
	Work         w;
	std::mt19937 g(1);
	w.owner.resize(bodies);
	for (int i = 0; i < bodies; i++)
		w.owner[i] = layout == Layout::Region ? (i < bodies / 2 ? 0 : 1) : mixed(layout) ? static_cast<int>(g() % 2) : (i >> 8) % 2;
	w.owned.resize(2);
	for (int i = 0; i < bodies; i++)
		w.owned[w.owner[i]].push_back(i);
	w.pairs.resize(2);
	const auto any = [&] { return static_cast<int>(g() % bodies); };
	for (int c = 0; c < contacts; c++) {
		const int   t   = c % 2;
		const auto& own = w.owned[t];
		const auto  mine = [&] { return own[g() % own.size()]; };
		if (layout == Layout::Shared) w.pairs[t].push_back({ any(), any() });
		else if (layout == Layout::FirstOwned) w.pairs[t].push_back({ mine(), any() });
		else w.pairs[t].push_back({ mine(), mine() });
	}
	return w;
}

template <class M> Timing run(Layout layout, int threads, int bodies, int contacts, int steps)
{
	const Work     w = makeWork(layout, bodies, contacts);
	std::vector<M> m(bodies);
	for (auto& x : m)
		for (int k = 0; k < 3; k++)
			x.pos[k] = x.vel[k] = x.angVel[k] = 1;
	double contactS = 0, bodyS = 0, sink = 0;
	for (int step = 0; step < steps; step++) {
		const auto t0 = Clock::now();
#pragma omp parallel num_threads(threads) reduction(+ : sink)
		{
			const int t = omp_get_thread_num();
			for (int u = 0; u < 2; u++)
				if (threads == 1 || u == t)
					for (const auto& p : w.pairs[u]) {
						const Motion &a = m[p.first], &b = m[p.second];
						sink += a.pos[0] * b.vel[1] + a.angVel[2] - b.pos[1] + a.inertia;
					}
		}
		const auto t1 = Clock::now();
#pragma omp parallel num_threads(threads)
		{
			const int t = omp_get_thread_num();
			for (int u = 0; u < 2; u++)
				if (threads == 1 || u == t)
					for (const int id : w.owned[u]) {
						Motion& x = m[id];
						for (int k = 0; k < 3; k++) {
							x.vel[k] += 1e-9 * x.pos[k];
							x.pos[k] += 1e-9 * x.vel[k];
							x.angVel[k] *= 1.0000001;
						}
					}
		}
		const auto t2 = Clock::now();
		contactS += seconds(t0, t1);
		bodyS += seconds(t1, t2);
	}
	if (sink == 42) std::puts(""); // keeps the reads
	return { contactS / steps * 1e6, bodyS / steps * 1e6 };
}

// One cache line handed back and forth between CPUs 0 and 1 [ns a round trip].
double roundTripNs(long trips)
{
	alignas(64) std::atomic<long> flag { 0 };
	const auto pin = [](int cpu) {
		cpu_set_t set;
		CPU_ZERO(&set);
		CPU_SET(cpu, &set);
		pthread_setaffinity_np(pthread_self(), sizeof set, &set);
	};
	std::thread other([&] {
		pin(1);
		for (long i = 0; i < trips; i++) {
			while (flag.load(std::memory_order_acquire) != 2 * i + 1) { }
			flag.store(2 * i + 2, std::memory_order_release);
		}
	});
	double     ns = 0;
	std::thread one([&] { // (not the main thread: the OpenMP team would inherit its pinning)
		pin(0);
		const auto t0 = Clock::now();
		for (long i = 0; i < trips; i++) {
			flag.store(2 * i + 1, std::memory_order_release);
			while (flag.load(std::memory_order_acquire) != 2 * i + 2) { }
		}
		ns = seconds(t0, Clock::now()) / trips * 1e9;
	});
	one.join();
	other.join();
	return ns;
}

int intOption(int argc, char** argv, const char* flag, int fallback)
{
	for (int i = 1; i + 1 < argc; i++)
		if (!std::strcmp(argv[i], flag)) {
			const int v = std::atoi(argv[i + 1]);
			if (v <= 0) {
				std::fprintf(stderr, "bench_coherence: %s = %s (allowed: a positive integer)\n", flag, argv[i + 1]);
				std::exit(2);
			}
			return v;
		}
	return fallback;
}

} // namespace

int main(int argc, char** argv)
{
	// Defaults: the paper drum (6244 bodies with the facets, ~12 000 real contacts a step).
	const int steps = intOption(argc, argv, "--steps", 3000), bodies = intOption(argc, argv, "--bodies", 6244),
	          contacts = intOption(argc, argv, "--contacts", 12000);
	if (std::thread::hardware_concurrency() < 2) {
		std::fprintf(stderr, "bench_coherence: needs 2 CPUs\n");
		return 2;
	}
	const double rt = roundTripNs(1000000);
	std::printf("cache line round trip CPU 0 <-> 1: %.0f ns\n", rt);
	std::printf("%-12s %7s %14s %14s\n", "layout", "threads", "contacts [us]", "bodies [us]");
	std::string json = "{\"round_trip_ns\": " + std::to_string(rt) + ", \"steps\": " + std::to_string(steps)
	        + ", \"bodies\": " + std::to_string(bodies) + ", \"contacts\": " + std::to_string(contacts) + ", \"rows\": [";
	bool first = true;
	for (const Layout l : { Layout::Shared, Layout::FirstOwned, Layout::Region, Layout::MixedOwned, Layout::MixedPadded })
		for (const int threads : { 1, 2 }) {
			const Timing t = l == Layout::MixedPadded ? run<PaddedMotion>(l, threads, bodies, contacts, steps)
			                                          : run<Motion>(l, threads, bodies, contacts, steps);
			std::printf("%-12s %7d %14.1f %14.1f\n", name(l), threads, t.contactUs, t.bodyUs);
			json += std::string(first ? "" : ", ") + "{\"layout\": \"" + name(l) + "\", \"threads\": " + std::to_string(threads)
			        + ", \"contact_pass_us\": " + std::to_string(t.contactUs) + ", \"body_pass_us\": " + std::to_string(t.bodyUs) + "}";
			first = false;
		}
	std::printf("%s]}\n", json.c_str());
	return 0;
}

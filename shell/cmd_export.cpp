// `taskphase export DB RUN[@ITER] -o agent.npz`: a trained PPO agent as numpy arrays.
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "batch/thread_pool.h"
#include "core/npz.h"
#include "learners/ppo.h"
#include "shell/commands.h"
#include "shell/trained_policy.h"
#include "store/results_store.h"
#include "store/sqlite.h"

namespace tp::shell {
namespace {

// The network of `pi` and what the policy needs around it: the observation normaliser and the
// layers' weights (row-major out x in, PyTorch's layout), biases and log-std, named as
// ActorCritic::layout() names them.
void write_agent(const ActorCritic& pi, const std::string& domain, const std::string& source,
                 const std::string& path) {
  const ActorCriticDef& d = pi.def();
  NpzWriter npz;
  npz.add_text("format", "taskphase-agent-1");
  npz.add_text("domain", domain);
  npz.add_text("source", source);
  npz.add_text("activation", enum_name(d.activation));
  npz.add_text("topology", d.shared ? "shared" : "separate");
  npz.add("obs_dim", {float(d.obs_dim)}, {});
  npz.add("act_dim", {float(d.act_dim)}, {});
  const ObsNormalizer& norm = pi.obs_normalizer();
  npz.add("normalize_obs", {norm.enabled() ? 1.0f : 0.0f}, {});
  npz.add("obs_clip", {float(norm.clip())}, {});
  std::vector<float> offset(size_t(d.obs_dim), 0.0f), scale(size_t(d.obs_dim), 1.0f);
  if (norm.enabled()) offset = norm.offset(), scale = norm.scale();
  npz.add("obs_offset", offset, {d.obs_dim});
  npz.add("obs_scale", scale, {d.obs_dim});
  const std::vector<float>& p = pi.params();
  std::string layers;
  const auto blocks = pi.layout();
  for (size_t k = 0; k < blocks.size(); ++k) {
    const ActorCritic::Block& b = blocks[k];
    const float* v = p.data() + b.offset;
    if (b.name.size() > 2 && b.name.compare(b.name.size() - 2, 2, ".W") == 0) {
      // Column-major out x in in the flat vector; the next block is this layer's bias (out).
      const int out = static_cast<int>(blocks[k + 1].size), in = static_cast<int>(b.size) / out;
      std::vector<float> w(b.size);
      for (int r = 0; r < out; ++r)
        for (int c = 0; c < in; ++c) w[size_t(r) * in + c] = v[size_t(c) * out + r];
      npz.add(b.name, w, {out, in});
      layers += (layers.empty() ? "" : " ") + b.name.substr(0, b.name.size() - 2);
    } else {
      npz.add(b.name, std::vector<float>(v, v + b.size), {static_cast<int>(b.size)});
    }
  }
  npz.add_text("layers", layers);
  npz.write(path);
}

int export_main(int argc, char** argv) {
  std::string db_path, spec, out;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-o" || a == "--output") {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "taskphase export: %s needs a file name\n", a.c_str());
        return 2;
      }
      out = argv[++i];
    } else if (a.size() > 1 && a[0] == '-') {
      std::fprintf(stderr, "taskphase export: unknown option '%s' (see taskphase export --help)\n",
                   a.c_str());
      return 2;
    } else if (db_path.empty()) {
      db_path = a;
    } else if (spec.empty()) {
      spec = a;
    } else {
      std::fprintf(stderr, "taskphase export: unexpected argument '%s'\n", a.c_str());
      return 2;
    }
  }
  if (db_path.empty() || spec.empty() || out.empty()) {
    std::fprintf(stderr, "taskphase export: usage: taskphase export DB RUN[@ITER] -o agent.npz\n");
    return 2;
  }
  char* end = nullptr;
  const long long run = std::strtoll(spec.c_str(), &end, 10);
  std::optional<int64_t> at;
  if (end != spec.c_str() && *end == '@') at = std::strtoll(end + 1, &end, 10);
  if (run < 1 || *end != '\0' || (at && *at < 0)) {
    std::fprintf(stderr, "taskphase export: '%s' is not RUN or RUN@ITER (a run id >= 1)\n",
                 spec.c_str());
    return 2;
  }
  try {
    std::string domain, algorithm;
    {
      // Read-only first: a path that is no results database is refused before anything opens
      // it for writing.
      store::Database db(db_path, /*readonly=*/true);
      auto st = db.prepare("SELECT domain, algorithm FROM runs WHERE id = ?1");
      st.bind(1, static_cast<int64_t>(run));
      if (!st.step()) throw std::runtime_error("no run " + std::to_string(run) + " in " + db_path);
      domain = st.text(0), algorithm = st.text(1);
    }
    if (algorithm == "her" || algorithm == "sail")
      throw std::runtime_error("run " + std::to_string(run) + " is a " + algorithm +
                               " run; export writes PPO agents (temporal, reward, ppo, rnd)");
    store::ResultsStore store(db_path);
    const auto c = store.latest_checkpoint(run, at);
    if (!c)
      throw std::runtime_error("run " + std::to_string(run) + " has no checkpoint" +
                               (at ? " at or before iteration " + std::to_string(*at) : ""));
    ThreadPool pool(1);
    const auto ppo = Ppo::load(agent_of_run_checkpoint(c->blob), &pool);
    const std::string source = db_path + ":" + std::to_string(run) + "@" + std::to_string(c->iter);
    write_agent(ppo->policy(), domain, source, out);
    std::printf("wrote %s (%s, %s agent of %s)\n", out.c_str(), domain.c_str(), algorithm.c_str(),
                source.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "taskphase export: %s\n", e.what());
    return 1;
  }
  return 0;
}

}  // namespace

extern const Command command_export{
    "export", "DB RUN[@ITER] -o agent.npz", "write a trained PPO agent as numpy arrays",
    "Writes the agent of run RUN's latest checkpoint (at or before iteration ITER) as an .npz\n"
    "archive that numpy.load reads: the network's layers (NAME.W row-major out x in, NAME.b),\n"
    "log_std, the observation normaliser (obs_offset, obs_scale, obs_clip, normalize_obs), the\n"
    "activation, the topology (shared trunk or separate actor and critic), the domain and where\n"
    "it came from. taskphase.load_policy(path) (python/) runs its forward pass in numpy.\n"
    "Nothing in the database changes. Off-policy runs (her, sail) are refused.\n",
    export_main};

}  // namespace tp::shell

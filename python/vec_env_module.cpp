// taskphase._core: the batched domains for Python, a thin translation of batch/VecEnv to numpy.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <malloc.h>

#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "batch/vec_env.h"
#include "core/config.h"
#include "engine/registry.h"

namespace py = pybind11;

namespace tp::python {
namespace {

using FloatArray = py::array_t<float, py::array::c_style>;

// A copy of `n` rows of `cols` floats: the engine overwrites its buffers on the next step.
FloatArray rows(const float* data, int n, int cols) {
  FloatArray out({n, cols});
  std::copy_n(data, size_t(n) * cols, out.mutable_data());
  return out;
}

py::array_t<bool> flags(const uint8_t* data, int n) {
  py::array_t<bool> out(n);
  bool* o = out.mutable_data();
  for (int i = 0; i < n; ++i) o[i] = data[i] != 0;
  return out;
}

// Domain options from Python keywords, as taskphase.make reads them from a Lua table.
Config options_of(const py::dict& kw) {
  Config c;
  for (const auto& [k, v] : kw) {
    const std::string key = py::str(k);
    if (py::isinstance<py::bool_>(v)) {
      c.set(key, v.cast<bool>());
    } else if (py::isinstance<py::int_>(v) || py::isinstance<py::float_>(v)) {
      c.set(key, v.cast<double>());
    } else if (py::isinstance<py::str>(v)) {
      c.set(key, v.cast<std::string>());
    } else if (py::isinstance<py::list>(v) || py::isinstance<py::tuple>(v)) {
      c.set(key, v.cast<std::vector<double>>());
    } else {
      throw py::value_error("option '" + key +
                            "' must be a bool, a number, a string or a list of numbers");
    }
  }
  return c;
}

class PyVecEnv {
 public:
  PyVecEnv(const std::string& name, int num_envs, uint64_t seed, int threads, const py::dict& kw) {
    Config c = options_of(kw);
    if (num_envs < 1 || num_envs > (1 << 20))
      throw py::value_error("num_envs must be in [1, 1048576], got " + std::to_string(num_envs));
    if (threads < 1 || threads > 256)
      throw py::value_error("threads must be in [1, 256], got " + std::to_string(threads));
    if (seed > (uint64_t(1) << 53)) throw py::value_error("seed must be in [0, 2^53]");
    try {
      env_ = std::make_unique<VecEnv>(make_domain(name, num_envs, c), seed, threads);
    } catch (const ConfigError& e) {
      throw py::value_error(e.what());
    }
  }

  const VecEnv& env() const {
    if (closed_) throw std::runtime_error("the environment is closed");
    return *env_;
  }
  VecEnv& env() {
    if (closed_) throw std::runtime_error("the environment is closed");
    return *env_;
  }

  FloatArray reset(std::optional<uint64_t> seed) {
    VecEnv& e = env();
    {
      py::gil_scoped_release release;
      seed ? e.reset(*seed) : e.reset();
    }
    return rows(e.obs(), e.size(), e.obs_dim());
  }

  // Checks the whole batch before anything steps: a bad row must not leave half the
  // instances a step ahead.
  std::vector<float> checked_actions(const py::array& a) const {
    const VecEnv& e = env();
    const std::string want =
        "(" + std::to_string(e.size()) + ", " + std::to_string(e.act_dim()) + ") float32 actions";
    if (!py::isinstance<py::array_t<float>>(a) || a.dtype().kind() != 'f' || a.itemsize() != 4)
      throw py::value_error("step() takes " + want + ", got dtype " +
                            std::string(py::str(a.dtype())));
    if (a.ndim() != 2 || a.shape(0) != e.size() || a.shape(1) != e.act_dim())
      throw py::value_error("step() takes " + want + ", got shape " +
                            std::string(py::str(py::tuple(py::cast(
                                std::vector<py::ssize_t>(a.shape(), a.shape() + a.ndim()))))));
    const FloatArray c = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(a);
    std::vector<float> out(c.data(), c.data() + c.size());
    for (size_t k = 0; k < out.size(); ++k)
      if (!std::isfinite(out[k]))
        throw py::value_error("step(): action row " + std::to_string(k / e.act_dim()) +
                              " holds a NaN or an infinity; nothing was stepped");
    return out;
  }

  // copy = false: the arrays are views of the engine's buffers (kept alive by `self`), valid
  // until the next step or reset overwrites them.
  py::tuple step(const py::array& actions, bool copy, const py::object& self) {
    const std::vector<float> act = checked_actions(actions);
    VecEnv& e = env();
    {
      py::gil_scoped_release release;
      e.step(act.data());
    }
    const int n = e.size();
    // The final observations only on a step where some episode ended (most steps end none).
    bool ended = false;
    for (int i = 0; i < n && !ended; ++i) ended = e.terminated()[i] || e.truncated()[i];
    py::object final_obs = py::none();
    if (!copy) {
      const auto view = [&](const float* p, std::vector<py::ssize_t> shape) {
        return py::array_t<float>(shape, p, self);
      };
      const auto flag_view = [&](const uint8_t* p) {
        return py::array(py::dtype("?"), {py::ssize_t(n)}, {py::ssize_t(1)}, p, self);
      };
      if (ended) final_obs = view(e.final_obs(), {n, e.obs_dim()});
      return py::make_tuple(view(e.obs(), {n, e.obs_dim()}), view(e.reward(), {n}),
                            flag_view(e.terminated()), flag_view(e.truncated()), final_obs);
    }
    if (ended) final_obs = rows(e.final_obs(), n, e.obs_dim());
    return py::make_tuple(rows(e.obs(), n, e.obs_dim()), rows(e.reward(), n, 1).reshape({n}),
                          flags(e.terminated(), n), flags(e.truncated(), n), final_obs);
  }

  FloatArray demonstrate() {
    VecEnv& e = env();
    std::vector<float> act(size_t(e.size()) * e.act_dim());
    {
      py::gil_scoped_release release;
      e.demonstrate(act.data());
    }
    return rows(act.data(), e.size(), e.act_dim());
  }

  FloatArray achieved_goal() const {
    const VecEnv& e = env();
    if (e.goal_dim() == 0) throw std::runtime_error("this domain is not goal-conditioned");
    return rows(e.achieved_goal(), e.size(), e.goal_dim());
  }

  // The goal each instance's current state achieves (after an autoreset: the new episode's).
  FloatArray current_achieved_goal() const {
    const VecEnv& e = env();
    if (e.goal_dim() == 0) throw std::runtime_error("this domain is not goal-conditioned");
    FloatArray out({e.size(), e.goal_dim()});
    for (int i = 0; i < e.size(); ++i)
      e.domain().achieved_goal(i, out.mutable_data() + size_t(i) * e.goal_dim());
    return out;
  }

  // The domain's reward of (achieved, desired) goal pairs, rows of goal_dim floats.
  py::array_t<float> compute_reward(const py::array& achieved, const py::array& desired) const {
    const VecEnv& e = env();
    const int g = e.goal_dim();
    if (g == 0) throw std::runtime_error("this domain is not goal-conditioned");
    const auto as_rows = [&](const py::array& a, const char* what) {
      const FloatArray c = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(a);
      if (!c || c.size() % g != 0 || (c.ndim() >= 1 && c.shape(c.ndim() - 1) != g))
        throw py::value_error(std::string("compute_reward: ") + what + " must have rows of " +
                              std::to_string(g) + " floats");
      return c;
    };
    const FloatArray a = as_rows(achieved, "achieved_goal"), d = as_rows(desired, "desired_goal");
    if (a.size() != d.size())
      throw py::value_error("compute_reward: achieved_goal and desired_goal differ in size");
    const int n = static_cast<int>(a.size() / g);
    py::array_t<float> out(n);
    e.domain().goal_reward(n, a.data(), d.data(), out.mutable_data());
    return out;
  }

  py::list episodes() {
    py::list out;
    const auto& keys = env().spec().episode_keys;
    for (const EpisodeRecord& r : env().take_episodes()) {
      py::dict d;
      d["instance"] = r.instance;
      d["episode"] = r.episode;
      d["return"] = r.ret;
      d["length"] = r.length;
      d["terminated"] = r.terminated;
      for (size_t k = 0; k < keys.size() && k < r.info.size(); ++k) d[keys[k].c_str()] = r.info[k];
      out.append(d);
    }
    return out;
  }

  // Refuses every later call; the engine's buffers live on with this object, so arrays handed
  // out without a copy (step(copy=False)) stay readable.
  void close() { closed_ = true; }
  bool closed() const { return closed_; }

 private:
  std::unique_ptr<VecEnv> env_;
  bool closed_ = false;
};

}  // namespace
}  // namespace tp::python

PYBIND11_MODULE(_core, m) {
  using tp::python::PyVecEnv;
  // Every step hands numpy fresh arrays of (num_envs x obs_dim) floats; above glibc's mmap
  // threshold each would be a new mapping and its page faults (2 ms a step for 1024 tank
  // instances, nine times the engine's own step). The heap keeps them instead, as the taskphase
  // binary does (learners/memory.cpp): process-wide, for the interpreter that imports this.
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  m.doc() = "taskphase's batched domains (C++), wrapped by taskphase.make_vec";
  m.def("domain_names", &tp::domain_names);
  py::class_<PyVecEnv>(m, "VecEnv")
      .def(py::init<const std::string&, int, uint64_t, int, const py::dict&>(), py::arg("name"),
           py::arg("num_envs"), py::arg("seed"), py::arg("threads"), py::arg("options"))
      .def("reset", &PyVecEnv::reset, py::arg("seed") = py::none())
      .def(
          "step",
          [](py::object self, const py::array& actions, bool copy) {
            return self.cast<PyVecEnv&>().step(actions, copy, self);
          },
          py::arg("actions"), py::arg("copy") = true)
      .def("demonstrate", &PyVecEnv::demonstrate)
      .def("achieved_goal", &PyVecEnv::achieved_goal)
      .def("current_achieved_goal", &PyVecEnv::current_achieved_goal)
      .def("compute_reward", &PyVecEnv::compute_reward)
      .def("episodes", &PyVecEnv::episodes)
      .def("close", &PyVecEnv::close)
      .def_property_readonly("closed", &PyVecEnv::closed)
      .def_property_readonly("num_envs", [](const PyVecEnv& e) { return e.env().size(); })
      .def_property_readonly("obs_dim", [](const PyVecEnv& e) { return e.env().obs_dim(); })
      .def_property_readonly("act_dim", [](const PyVecEnv& e) { return e.env().act_dim(); })
      .def_property_readonly("goal_dim", [](const PyVecEnv& e) { return e.env().goal_dim(); })
      .def_property_readonly("obs_low",
                             [](const PyVecEnv& e) { return e.env().spec().observation.low; })
      .def_property_readonly("obs_high",
                             [](const PyVecEnv& e) { return e.env().spec().observation.high; })
      .def_property_readonly("act_low", [](const PyVecEnv& e) { return e.env().spec().action.low; })
      .def_property_readonly("act_high",
                             [](const PyVecEnv& e) { return e.env().spec().action.high; })
      .def_property_readonly("max_episode_steps",
                             [](const PyVecEnv& e) { return e.env().spec().max_episode_steps; })
      .def_property_readonly("episode_keys",
                             [](const PyVecEnv& e) { return e.env().spec().episode_keys; })
      .def_property_readonly("demo_random_prob",
                             [](const PyVecEnv& e) { return e.env().spec().demo_random_prob; });
}

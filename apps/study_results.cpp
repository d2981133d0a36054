// A study file's results over its points (see study_results.hpp).
#include "study_results.hpp"

#include "fitting.hpp"

#include <cmath>
#include <cstdint>
#include <fstream>
#include <map>
#include <string>

#include "granwave/core/errors.hpp"
#include "granwave/core/profile.hpp"
#include "granwave/fit/derived.hpp"
#include "granwave/fit/dispersion_map.hpp"
#include "granwave/fit/ensemble.hpp"

namespace granwave::app {

namespace fs = std::filesystem;
using json = nlohmann::json;
using fit::cplx;

namespace {

json num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

// A JSON file, or null where it is missing or not JSON (a run that failed before writing it).
json read_or_null(const fs::path& file) {
  std::ifstream in(file);
  return in ? json::parse(in, nullptr, false) : json(nullptr);
}

// A value at a path of keys, NaN where a key is missing.
double value_at(const json& j, std::initializer_list<const char*> keys) {
  const json* v = &j;
  for (const char* k : keys) {
    if (!v->is_object() || !v->contains(k)) return std::nan("");
    v = &(*v)[k];
  }
  return v->is_number() ? v->get<double>() : std::nan("");
}

// Mean and standard error over the replicas, and the mean of their own errors where given.
void put(json& ens, const std::string& name, const std::vector<double>& v) {
  const auto e = fit::ensemble(v);
  ens[name] = num(e.mean);
  ens[name + "_err"] = num(e.standard_error);
}

// The rms over a profile's fitted heights of |P| / A: the response per unit drive, which does
// not depend on A where the response is linear.
double response_per_amplitude(const fit::ProfileData& d, double amplitude_d) {
  double s = 0;
  for (const auto& p : d.p) s += std::norm(p);
  return std::sqrt(s / static_cast<double>(d.p.size())) / amplitude_d;
}

bool is_drive_axis(const std::string& axis) { return axis == "drive.frequency_hz" || axis == "drive.wavelength_d"; }

}  // namespace

json study_results_json(const Study& st, const std::vector<ReplicaResult>& runs, const fs::path& out) {
  json points = json::array();
  struct PointSummary {
    double omega = std::nan(""), k = std::nan("");
    cplx q;
    double q_re_err = std::nan(""), q_im_err = std::nan("");
    bool ensemble_errors = false;
  };
  std::vector<PointSummary> summaries(st.points.size());
  std::vector<json> ensembles(st.points.size());
  std::vector<std::map<std::int64_t, double>> per_a_by_seed(st.points.size());
  // Each point's values by seed, for the sweep's paired differences.
  std::map<std::string, std::vector<std::map<std::int64_t, double>>> by_seed;
  for (const char* q : {"c", "D", "pressure", "contacts_per_disk", "drive_power_fraction"})
    by_seed[q].resize(st.points.size());
  for (std::size_t p = 0; p < st.points.size(); ++p) {
    std::vector<double> c, D, qr, qi, ce, De, qre, qie, pressure, contacts, drive, sub, per_a;
    std::vector<fit::ProfileData> profiles;
    std::vector<std::string> profile_names;
    json names = json::array();
    const Case* any = nullptr;
    for (const auto& r : runs) {
      if (r.point != p) continue;
      any = r.c;
      names.push_back(r.dir.filename().string());
      const json run = read_or_null(r.dir / "run.json"), analysis = read_or_null(r.dir / "analysis" / "analysis.json");
      pressure.push_back(value_at(run, {"packing", "pressure"}));
      contacts.push_back(value_at(run, {"packing", "mean_contacts"}));
      drive.push_back(value_at(analysis, {"fields", "E", "response", "drive"}));
      const std::int64_t seed = r.c->system.seed;
      by_seed["pressure"][p][seed] = pressure.back();
      by_seed["contacts_per_disk"][p][seed] = contacts.back();
      by_seed["drive_power_fraction"][p][seed] = drive.back();
      sub.push_back(value_at(analysis, {"fields", "E", "response", "largest_subharmonic", "fraction"}));
      if (r.data) {
        profiles.push_back(*r.data);
        profile_names.push_back(r.e_profile.string());
        per_a.push_back(response_per_amplitude(*r.data, r.c->drive.amplitude_d));
        per_a_by_seed[p][r.c->system.seed] = per_a.back();
        summaries[p].omega = r.data->omega;
        summaries[p].k = r.data->k;
      }
      if (!r.primary) continue;
      const auto& f = *r.primary;
      c.push_back(f.c), D.push_back(f.D), qr.push_back(f.q.real()), qi.push_back(f.q.imag());
      by_seed["c"][p][r.c->system.seed] = f.c;
      by_seed["D"][p][r.c->system.seed] = f.D;
      ce.push_back(f.c_err_scaled), De.push_back(f.D_err_scaled);
      qre.push_back(f.q_re_err * f.misfit_scale), qie.push_back(f.q_im_err * f.misfit_scale);
    }
    json params = json::object();
    for (const auto& [axis, value] : st.points[p].parameters) params[axis] = json::parse(value, nullptr, false);
    json ens;
    put(ens, "c", c);
    put(ens, "D", D);
    put(ens, "q_re", qr);
    put(ens, "q_im", qi);
    // l = 3 D / c_L (docs/physics.md): the spring network's speed is the case's, not the fit's.
    if (any) {
      const double cl = fit::spring_network_speed(reference(*any));
      std::vector<double> l;
      for (const double d : D) l.push_back(fit::mean_free_path(d, cl));
      put(ens, "l", l);
      ens["l_unit"] = "L";
    }
    put(ens, "pressure", pressure);
    put(ens, "contacts_per_disk", contacts);
    put(ens, "drive_power_fraction", drive);
    put(ens, "largest_subharmonic_fraction", sub);
    put(ens, "response_per_amplitude", per_a);
    ens["t68"] = num(fit::ensemble(c).t68);
    ens["fitted_replicas"] = c.size();
    ens["replica_fit_c_err_mean"] = num(fit::ensemble(ce).mean);
    ens["replica_fit_D_err_mean"] = num(fit::ensemble(De).mean);
    if (c.size() < 2) ens["note"] = "one replica: the error over packings is unknown; the replicas' fit errors exclude it";
    auto& s = summaries[p];
    s.q = cplx(fit::ensemble(qr).mean, fit::ensemble(qi).mean);
    s.ensemble_errors = qr.size() >= 2;
    s.q_re_err = s.ensemble_errors ? fit::ensemble(qr).standard_error : fit::ensemble(qre).mean;
    s.q_im_err = s.ensemble_errors ? fit::ensemble(qi).standard_error : fit::ensemble(qie).mean;
    json point{{"name", st.points[p].name}, {"parameters", params}, {"replicas", names.size()},
               {"omega", num(s.omega)}, {"k", num(s.k)}, {"ensemble", ens}, {"runs", names}};
    if (profiles.size() >= 2) try {
        const auto model = runs[0].c->fit.model;
        const auto m = fit::fit_mean_profile(profiles, profile_names, model);
        Profile mp = read_profile_csv(profile_names[0]);
        mp.set("source", "mean of " + std::to_string(profiles.size()) + " replicas (granwave run " + st.file.string() + ")");
        mp.set("replicas", static_cast<double>(profiles.size()));
        mp.set("errors", "standard error over the replicas at each height");
        mp.z = m.mean.z;
        mp.p = m.mean.p;
        mp.err.clear();
        for (const double w : m.mean.w) mp.err.emplace_back(1.0 / w, 1.0 / w);
        const fs::path file = out / "points" / st.points[p].name / "profile_E_mean.csv";
        fs::create_directories(file.parent_path());
        write_profile_csv(file, mp);
        point["mean_profile"] = {{"file", file.string()}, {"model", std::string(fit::to_string(model))},
                                 {"status", to_string(m.fit.summary.status)}, {"summary", fit::brief_report(m.fit)},
                                 {"c", num(m.fit.c)}, {"D", num(m.fit.D)}, {"q_re", num(m.fit.q.real())},
                                 {"q_im", num(m.fit.q.imag())}, {"c_err", num(m.c_err)}, {"D_err", num(m.D_err)},
                                 {"q_re_err", num(m.q_re_err)}, {"q_im_err", num(m.q_im_err)},
                                 {"t68", num(m.t68)}, {"jackknife_fits", m.jackknife_fits},
                                 {"fit_c_err", num(m.fit.c_err_scaled)}, {"fit_D_err", num(m.fit.D_err_scaled)},
                                 {"reduced_chi2", num(m.fit.summary.reduced_chi2)}};
      } catch (const InputError& e) {  // replicas that share no heights: their fits stand alone
        point["mean_profile"] = {{"skipped", e.what()}};
      }
    ensembles[p] = ens;
    points.push_back(point);
  }
  json result{{"points", points}};

  // One axis: each quantity against it, in the points' order.
  if (st.axes.size() == 1) {
    const std::string& axis = st.axes[0];
    json sw{{"axis", axis}, {"values", json::array()}};
    const char* quantities[] = {"c", "D", "l", "pressure", "contacts_per_disk", "drive_power_fraction",
                                "largest_subharmonic_fraction", "response_per_amplitude"};
    for (std::size_t p = 0; p < st.points.size(); ++p) {
      sw["values"].push_back(points[p]["parameters"][axis]);
      for (const char* q : quantities) {
        sw[q].push_back(ensembles[p].value(q, json(nullptr)));
        sw[std::string(q) + "_err"].push_back(ensembles[p].value(std::string(q) + "_err", json(nullptr)));
      }
    }
    // The response per unit amplitude relative to the smallest amplitude's, seed by seed (the
    // same packing driven harder; its own scatter cancels): 1 where the response is linear.
    if (axis == "drive.amplitude_d") {
      std::size_t smallest = 0;
      for (std::size_t p = 1; p < st.points.size(); ++p)
        if (sw["values"][p].get<double>() < sw["values"][smallest].get<double>()) smallest = p;
      for (std::size_t p = 0; p < st.points.size(); ++p) {
        std::vector<double> ratio;
        for (const auto& [seed, v] : per_a_by_seed[p])
          if (const auto it = per_a_by_seed[smallest].find(seed); it != per_a_by_seed[smallest].end())
            ratio.push_back(v / it->second);
        const auto e = fit::ensemble(ratio);
        sw["response_per_amplitude_relative"].push_back(num(e.mean));
        sw["response_per_amplitude_relative_err"].push_back(num(e.standard_error));
      }
    }
    // Every point against the first, seed by seed (each seed's packing made at both points,
    // or the same packing where the axis leaves it alone): the mean difference over the seeds
    // both have, its standard error and their ratio t, relative for c, D and the pressure,
    // absolute for contacts per disk and the fraction of power at omega. The statistic the
    // accuracy-per-cost comparisons use: a change is inside the packings' scatter when |t| is
    // small and the difference below the seeds' own standard deviation.
    json paired{{"reference", sw["values"][0]},
                {"relative", {"c", "D", "pressure"}},
                {"absolute", {"contacts_per_disk", "drive_power_fraction"}}};
    for (const auto& [q, points_by_seed] : by_seed) {
      const bool relative = q == "c" || q == "D" || q == "pressure";
      json jq{{"difference", json::array()}, {"err", json::array()}, {"t", json::array()}, {"pairs", json::array()}};
      for (std::size_t p = 0; p < st.points.size(); ++p) {
        std::vector<double> d;
        for (const auto& [seed, v] : points_by_seed[p])
          if (const auto it = points_by_seed[0].find(seed); it != points_by_seed[0].end() && std::isfinite(v) &&
                                                             std::isfinite(it->second))
            d.push_back(relative ? v / it->second - 1.0 : v - it->second);
        const auto e = fit::ensemble(d);
        jq["difference"].push_back(num(e.mean));
        jq["err"].push_back(num(e.standard_error));
        jq["t"].push_back(num(e.standard_error > 0 ? e.mean / e.standard_error : std::nan("")));
        jq["pairs"].push_back(d.size());
      }
      paired[q] = jq;
    }
    sw["paired"] = paired;
    result["sweep"] = sw;
  }

  // The dispersion map: every axis one of the drive's frequency and wavelength.
  bool map = st.points.size() >= 2 && !st.axes.empty();
  for (const auto& a : st.axes) map = map && is_drive_axis(a);
  if (map) {
    std::vector<fit::MapPoint> mp;
    std::vector<std::size_t> index;
    bool ensemble_errors = true;
    for (std::size_t p = 0; p < summaries.size(); ++p) {
      const auto& s = summaries[p];
      if (!(std::isfinite(s.q.real()) && s.q_re_err > 0 && s.q_im_err > 0 && std::isfinite(s.omega))) continue;
      mp.push_back({s.omega, s.k, s.q, s.q_re_err, s.q_im_err});
      index.push_back(p);
      ensemble_errors = ensemble_errors && s.ensemble_errors;
    }
    json m{{"errors", ensemble_errors ? "ensemble over seeds (the packings' scatter included)"
                                      : "the replicas' fit errors (one seed somewhere: the packings' scatter excluded)"},
           {"points", json::array()}, {"models", json::array()}};
    for (std::size_t i = 0; i < mp.size(); ++i)
      m["points"].push_back({{"name", st.points[index[i]].name}, {"omega", mp[i].omega}, {"k", mp[i].k},
                             {"q_re", mp[i].q.real()}, {"q_im", mp[i].q.imag()},
                             {"q_re_err", mp[i].q_re_err}, {"q_im_err", mp[i].q_im_err}});
    for (const auto model : fit::models_for(mp)) {
      try {
        const auto f = fit::fit_dispersion_map(mp, model);
        json jm{{"D_model", std::string(fit::to_string(model))}, {"status", to_string(f.summary.status)},
                {"message", f.summary.message}, {"c", f.c}, {"c_err", num(f.c_err)}, {"D0", f.D0},
                {"D0_err", num(f.D0_err)}, {"chi2", f.summary.chi2}, {"dof", f.summary.dof},
                {"reduced_chi2", f.summary.reduced_chi2}, {"aic", f.summary.aic},
                {"misfit_scale", f.misfit_scale}, {"residual_re", f.residual_re}, {"residual_im", f.residual_im}};
        if (model != fit::DiffusivityModel::constant) jm["beta"] = f.beta, jm["beta_err"] = num(f.beta_err);
        if (model == fit::DiffusivityModel::omega_k_power)
          jm["gamma"] = f.gamma, jm["gamma_err"] = num(f.gamma_err), jm["k_ref"] = f.k_ref;
        json qm = json::array();
        for (const auto& q : f.q_model) qm.push_back({q.real(), q.imag()});
        jm["q_model"] = qm;
        m["models"].push_back(jm);
      } catch (const InputError& e) {
        m["models"].push_back({{"D_model", std::string(fit::to_string(model))}, {"skipped", e.what()}});
      }
    }
    // The AIC's choice; a model with more parameters must lower it by more than 2 to be taken
    // over the simpler one before it.
    std::string preferred;
    double preferred_aic = INFINITY;
    for (const auto& jm : m["models"]) {
      if (!jm.contains("aic") || jm["status"] != "converged") continue;
      if (preferred.empty() || jm["aic"].get<double>() < preferred_aic - 2.0)
        preferred = jm["D_model"], preferred_aic = jm["aic"];
    }
    m["preferred"] = preferred.empty() ? json(nullptr) : json(preferred);
    result["dispersion_map"] = m;
  }
  return result;
}

}  // namespace granwave::app

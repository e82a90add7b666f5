#include "obm/pd/crack_growth.hpp"

#include <hdf5.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <tuple>

#include "obm/errors.hpp"
#include "obm/expression.hpp"
#include "obm/log.hpp"

namespace obm::pd {
namespace {

constexpr const char* kCsv = "growth.csv";
constexpr const char* kFields = "growth_fields";
constexpr const char* kCheckpoint = "growth_checkpoint.txt";

std::string stepGroup(size_t step) {
  std::ostringstream name;
  name << "/steps/" << step;
  return name.str();
}

// One HDF5 file for the whole run, opened per step and closed after it, so a
// run stopped between steps leaves every completed step readable.
class SeriesFile {
 public:
  SeriesFile(const std::filesystem::path& h5, bool fresh) {
    file_ = fresh || !std::filesystem::exists(h5) ? H5Fcreate(h5.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT)
                                                   : H5Fopen(h5.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    if (file_ < 0) throw Error("HDF5: cannot open " + h5.string() + " for writing");
  }
  ~SeriesFile() {
    if (file_ >= 0) H5Fclose(file_);
  }
  SeriesFile(const SeriesFile&) = delete;
  SeriesFile& operator=(const SeriesFile&) = delete;

  bool exists(const std::string& path) const {
    for (size_t end = path.find('/', 1);; end = path.find('/', end + 1)) {
      if (H5Lexists(file_, path.substr(0, end).c_str(), H5P_DEFAULT) <= 0) return false;
      if (end == std::string::npos) return true;
    }
  }
  // A dataset of rows × columns doubles; one of that name (a step written
  // before a resume) is replaced.
  void write(const std::string& path, const double* data, size_t rows, int columns) {
    if (exists(path)) H5Ldelete(file_, path.c_str(), H5P_DEFAULT);
    hsize_t dims[2] = {rows, hsize_t(columns)};
    const hid_t space = H5Screate_simple(columns == 1 ? 1 : 2, dims, nullptr);
    const hid_t links = H5Pcreate(H5P_LINK_CREATE);
    H5Pset_create_intermediate_group(links, 1);
    const hid_t set = H5Dcreate2(file_, path.c_str(), H5T_NATIVE_DOUBLE, space, links, H5P_DEFAULT, H5P_DEFAULT);
    const herr_t status = set < 0 ? -1 : H5Dwrite(set, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, data);
    if (set >= 0) H5Dclose(set);
    H5Pclose(links);
    H5Sclose(space);
    if (status < 0) throw Error("HDF5: cannot write " + path);
  }
  void close() {
    const herr_t status = H5Fclose(file_);
    file_ = -1;
    if (status < 0) throw Error("HDF5: cannot close the growth fields");
  }

 private:
  hid_t file_ = -1;
};

// The fields of a step and their components, in the order the XDMF lists them.
const std::vector<std::pair<std::string, int>>& stepFields() {
  static const std::vector<std::pair<std::string, int>> fields{
      {"displacement", 3}, {"damage", 1}, {"force_density", 3}, {"dilatation", 1}, {"bond_count", 1}};
  return fields;
}

std::string dataItem(const std::string& dataset, size_t rows, int columns) {
  std::ostringstream out;
  out << "<DataItem Dimensions=\"" << rows;
  if (columns > 1) out << " " << columns;
  out << "\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" << kFields << ".h5:" << dataset << "</DataItem>";
  return out.str();
}

// Replaces `file` only once the new text is complete (a stop mid-write keeps the old one).
void writeAtomically(const std::filesystem::path& file, const std::string& text) {
  const std::filesystem::path partial = file.string() + ".partial";
  {
    std::ofstream out(partial);
    out << text;
    if (!out) throw Error("cannot write " + partial.string());
  }
  std::filesystem::rename(partial, file);
}

std::vector<GrowthStep> readCsvRows(const std::filesystem::path& file, size_t last_step) {
  std::ifstream in(file);
  if (!in) throw ConfigError(file.string() + ": cannot read the growth table of the run to resume");
  std::vector<GrowthStep> rows;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (line.empty() || line.rfind("step,", 0) == 0) continue;
    std::stringstream row(line);
    std::vector<double> v;
    std::string cell;
    while (std::getline(row, cell, ',')) v.push_back(cell == "nan" ? std::nan("") : std::stod(cell));
    if (v.size() != 8)
      throw ConfigError(file.string() + ":" + std::to_string(number) + ": expected the 8 columns " + growthCsvHeader());
    GrowthStep s{size_t(v[0]), v[1], v[2], v[3], v[4], size_t(v[5]), size_t(v[6]), size_t(v[7])};
    if (s.step <= last_step) rows.push_back(s);
  }
  if (rows.size() != last_step)
    throw ConfigError(file.string() + ": holds " + std::to_string(rows.size()) + " rows of the " +
                      std::to_string(last_step) + " steps its checkpoint completed");
  return rows;
}

}  // namespace

void writeGrowthCheckpoint(const std::filesystem::path& file, const GrowthCheckpoint& checkpoint) {
  std::ostringstream out;
  out.precision(17);
  out << "# pd_solver crack growth: the last completed step and every broken bond (point indices i < j)\n"
      << "step " << checkpoint.step << "\npoints " << checkpoint.points << "\ncritical_stretch "
      << checkpoint.critical_stretch << "\nbroken " << checkpoint.broken.size() << "\n";
  for (const auto& [i, j] : checkpoint.broken) out << i << " " << j << "\n";
  writeAtomically(file, out.str());
}

GrowthCheckpoint readGrowthCheckpoint(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw ConfigError(file.string() + ": no checkpoint to resume from (a crack growth run writes one per step)");
  GrowthCheckpoint c;
  std::string line;
  int number = 0;
  auto bad = [&](const std::string& what) {
    throw ConfigError(file.string() + ":" + std::to_string(number) + ": " + what);
  };
  auto field = [&](const char* name) {
    while (std::getline(in, line)) {
      ++number;
      if (line.empty() || line[0] == '#') continue;
      std::istringstream row(line);
      std::string key;
      double value = 0;
      if (!(row >> key >> value) || key != name) bad(std::string("expected '") + name + " VALUE'");
      return value;
    }
    bad(std::string("ends before '") + name + "'");
    return 0.0;
  };
  c.step = size_t(field("step"));
  c.points = size_t(field("points"));
  c.critical_stretch = field("critical_stretch");
  const size_t count = size_t(field("broken"));
  for (size_t k = 0; k < count; ++k) {
    if (!std::getline(in, line)) bad("ends after " + std::to_string(k) + " of its " + std::to_string(count) + " bonds");
    ++number;
    std::istringstream row(line);
    long long i = -1, j = -1;
    if (!(row >> i >> j) || i < 0 || j <= i) bad("expected a bond 'i j' with 0 ≤ i < j");
    c.broken.emplace_back(int32_t(i), int32_t(j));
  }
  mergeBonds(c.broken, {});  // sorted, as BondList is
  return c;
}

GrowthRun::GrowthRun(NonlocalProblem& problem, std::vector<double> controls, std::filesystem::path run_dir)
    : problem_(problem),
      growth_(*problem.discretization().settings.growth),
      controls_(std::move(controls)),
      run_dir_(std::move(run_dir)),
      failure_(problem.points(), problem.discretization().settings, growth_.failure) {
  const PointCloud& p = problem.points();
  // Each constrained point's prescribed displacement at load factor 1.
  std::vector<Vec3> prescribed(p.size(), Vec3::Zero());
  std::vector<char> constrained(p.size(), 0);
  for (size_t i = 0; i < p.size(); ++i)
    if (p.region[i] == Region::kDirichlet) prescribed[i] = p.prescribed[i], constrained[i] = 1;
  const std::vector<size_t>& control = problem.controlPoints();
  for (size_t k = 0; k < control.size(); ++k) {
    prescribed[control[k]] = Vec3(controls_[3 * k], controls_[3 * k + 1], controls_[3 * k + 2]);
    constrained[control[k]] = 1;
  }
  const std::string& where = growth_.load_path.loaded_where;
  const std::unique_ptr<Expression> condition =
      where.empty() ? nullptr
                    : std::make_unique<Expression>(where, problem.discretization().settings.constants,
                                                   "pd.load_path.loaded_where");
  Vec3 mean = Vec3::Zero();
  for (size_t i = 0; i < p.size(); ++i) {
    if (!constrained[i]) continue;
    const bool loaded = condition ? (*condition)(p.x[i][0], p.x[i][1], p.x[i][2]) != 0 : prescribed[i].norm() > 0;
    if (!loaded) continue;
    loaded_.push_back(i);
    mean += prescribed[i];
  }
  if (loaded_.empty())
    throw ConfigError(where.empty() ? "pd.load_path: no constrained point has a non-zero prescribed displacement to "
                                      "scale; give a dirichlet region u or the controls a non-zero value"
                                    : "pd.load_path.loaded_where: '" + where + "' holds at no dirichlet or control point");
  if (!(mean.norm() > 0))
    throw ConfigError("pd.load_path.loaded_where: the loaded points' prescribed displacements average to zero, so "
                      "they give no load direction; select one side (for two grips pulled apart, the upper one)");
  load_direction_ = mean.normalized();
}

GrowthRun::~GrowthRun() = default;

void GrowthRun::resume() {
  const GrowthCheckpoint c = readGrowthCheckpoint(run_dir_ / kCheckpoint);
  const std::string source = (run_dir_ / kCheckpoint).string();
  if (c.points != problem_.points().size())
    throw ConfigError(source + ": written for " + std::to_string(c.points) + " points, the scene has " +
                      std::to_string(problem_.points().size()) + ": not this scene's run");
  if (std::abs(c.critical_stretch - growth_.failure.critical_stretch) > 1e-12 * growth_.failure.critical_stretch) {
    std::ostringstream msg;
    msg.precision(17);
    msg << source << ": written with critical stretch " << c.critical_stretch << ", the scene gives "
        << growth_.failure.critical_stretch << ": not this scene's run";
    throw ConfigError(msg.str());
  }
  if (c.step > growth_.load_path.factors.size())
    throw ConfigError(source + ": step " + std::to_string(c.step) + " completed, the scene's load path has " +
                      std::to_string(growth_.load_path.factors.size()) + " steps");
  for (const auto& [i, j] : c.broken)
    if (!failure_.isBond(i, j))
      throw ConfigError(source + ": (" + std::to_string(i) + ", " + std::to_string(j) +
                        ") is not a bond of this scene: not this scene's run");
  steps_ = readCsvRows(run_dir_ / kCsv, c.step);
  // The load path may go on beyond the run's, not differ from it.
  const std::vector<double>& factors = growth_.load_path.factors;
  for (const GrowthStep& s : steps_)
    if (std::abs(s.load_factor - factors[s.step - 1]) > 1e-12 * std::abs(factors[s.step - 1])) {
      std::ostringstream msg;
      msg.precision(17);
      msg << (run_dir_ / kCsv).string() << ": step " << s.step << " ran at load factor " << s.load_factor
          << ", the scene's pd.load_path gives " << factors[s.step - 1] << ": not this scene's run";
      throw ConfigError(msg.str());
    }
  failure_.markBroken(c.broken);
  problem_.removeBonds(c.broken);
  obm::log::info() << "resuming " << run_dir_.string() << " after step " << c.step << " of "
                   << growth_.load_path.factors.size() << " with " << c.broken.size() << " broken bonds";
}

void GrowthRun::run() {
  const std::vector<double>& factors = growth_.load_path.factors;
  if (steps_.size() == factors.size()) {
    obm::log::info() << "crack growth: all " << factors.size() << " steps are done";
    return;
  }
  for (size_t k = steps_.size(); k < factors.size(); ++k) {
    const size_t step = k + 1;
    GrowthStep done;
    try {
      done = solveStep(step, factors[k]);
    } catch (const NumericalError& e) {
      std::ostringstream msg;
      msg << "crack growth stopped at step " << step << " (load factor " << factors[k] << "): " << e.what() << "; "
          << steps_.size() << " completed step(s) are written in " << run_dir_.string();
      throw NumericalError(msg.str());
    }
    steps_.push_back(done);
    writeStep(done);
    std::ostringstream line;
    line << "step " << step << "/" << factors.size() << ": load factor " << done.load_factor << ", reaction "
         << done.reaction << ", displacement " << done.displacement << ", crack length " << done.crack_length
         << ", " << done.new_bonds << " bonds broken (" << done.broken_bonds << " in all), " << done.resolves
         << " re-solves";
    obm::log::info() << line.str();
  }
}

GrowthStep GrowthRun::solveStep(size_t step, double factor) {
  const FailureSettings& f = growth_.failure;
  problem_.setLoadFactor(factor);
  GrowthStep s;
  s.step = step;
  s.load_factor = factor;
  double reaction_before_failure = 0;
  for (;;) {
    u_ = problem_.solve(controls_);
    if (s.resolves == 0) reaction_before_failure = loadAndDisplacement().first;
    const BondList breaking = failure_.overThreshold(u_);
    if (breaking.empty()) break;
    if (s.resolves == size_t(f.max_resolves)) {
      std::ostringstream msg;
      msg << breaking.size() << " bonds are still over the threshold after " << s.resolves
          << " re-solves at this load (pd.failure.max_resolves = " << f.max_resolves
          << "): no equilibrium without further failure was reached";
      throw NumericalError(msg.str());
    }
    failure_.markBroken(breaking);
    s.new_bonds += breaking.size();
    obm::log::debug() << "step " << step << ": " << breaking.size() << " bonds over s_c = " << f.critical_stretch
                      << " broken, solving again";
    try {
      problem_.removeBonds(breaking);
    } catch (const NumericalError& e) {
      // A floating piece (checkConnected), or points whose remaining bonds
      // cannot hold them (the factorization fails).
      std::ostringstream msg;
      msg << "the body has come apart after " << failure_.broken().size() << " broken bonds: " << e.what();
      throw NumericalError(msg.str());
    }
    ++s.resolves;
  }
  s.broken_bonds = failure_.broken().size();
  s.crack_length = failure_.crackLength(failure_.damage());
  std::tie(s.reaction, s.displacement) = loadAndDisplacement();
  // At fixed displacement the load falls as bonds break within the step: the
  // step's end is an equilibrium, the path to it is not resolved.
  if (s.new_bonds > 0 && s.reaction < reaction_before_failure) {
    std::ostringstream note;
    note << "step " << step << ": the load fell from " << reaction_before_failure << " to " << s.reaction
         << " at fixed displacement while " << s.new_bonds
         << " bonds broke (unstable growth within the step; smaller steps resolve its path)";
    obm::log::info() << note.str();
  }
  return s;
}

std::pair<double, double> GrowthRun::loadAndDisplacement() const {
  // The reaction: the force the grips exert on the body, (K u)_i = V_i (−L_i).
  const Eigen::VectorXd force_density = problem_.forceDensity(u_);
  Vec3 reaction = Vec3::Zero(), displacement = Vec3::Zero();
  for (size_t i : loaded_) {
    reaction += problem_.points().volume[i] * force_density.segment<3>(3 * Eigen::Index(i));
    displacement += u_.segment<3>(3 * Eigen::Index(i));
  }
  return {reaction.dot(load_direction_), displacement.dot(load_direction_) / double(loaded_.size())};
}

void GrowthRun::writeStep(const GrowthStep& step) {
  std::filesystem::create_directories(run_dir_);
  const PointCloud& p = problem_.points();
  const size_t n = p.size();
  {
    SeriesFile file(run_dir_ / (std::string(kFields) + ".h5"), step.step == 1);
    if (!file.exists("/mesh/coordinates")) {
      std::vector<double> x(3 * n);
      for (size_t i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) x[3 * i + c] = p.x[i][c];
      file.write("/mesh/coordinates", x.data(), n, 3);
    }
    const Eigen::VectorXd force_density = problem_.forceDensity(u_);
    const Eigen::VectorXd dilatation = problem_.dilatation(u_);
    const std::vector<double> damage = failure_.damage();
    std::vector<double> bonds(n);
    for (size_t i = 0; i < n; ++i) bonds[i] = double(problem_.bondCount(i));
    const std::string group = stepGroup(step.step);
    file.write(group + "/displacement", u_.data(), n, 3);
    file.write(group + "/damage", damage.data(), n, 1);
    file.write(group + "/force_density", force_density.data(), n, 3);
    file.write(group + "/dilatation", dilatation.data(), n, 1);
    file.write(group + "/bond_count", bonds.data(), n, 1);
    file.close();
  }
  writeXdmf();
  writeCsv();
  // Last: a checkpoint names only a step whose outputs are all written.
  writeGrowthCheckpoint(run_dir_ / kCheckpoint,
                        {step.step, n, growth_.failure.critical_stretch, failure_.broken()});
}

void GrowthRun::writeCsv() const {
  std::ostringstream out;
  out.precision(17);
  out << growthCsvHeader() << "\n";
  for (const GrowthStep& s : steps_)
    out << s.step << "," << s.load_factor << "," << s.reaction << "," << s.displacement << ","
        << s.crack_length << "," << s.broken_bonds << "," << s.new_bonds << "," << s.resolves << "\n";
  writeAtomically(run_dir_ / kCsv, out.str());
}

void GrowthRun::writeXdmf() const {
  const size_t n = problem_.points().size();
  std::ostringstream x;
  x << "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n<Domain>\n"
    << "  <Grid Name=\"crack_growth\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (const GrowthStep& s : steps_) {
    const std::string group = stepGroup(s.step);
    x << "    <Grid Name=\"step " << s.step << "\" GridType=\"Uniform\">\n"
      << "      <Time Value=\"" << s.step << "\"/>\n"
      << "      <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << n << "\" NodesPerElement=\"1\"/>\n"
      << "      <Geometry GeometryType=\"XYZ\">" << dataItem("/mesh/coordinates", n, 3) << "</Geometry>\n";
    for (const auto& [name, components] : stepFields())
      x << "      <Attribute Name=\"" << name << "\" AttributeType=\"" << (components == 3 ? "Vector" : "Scalar")
        << "\" Center=\"Node\">" << dataItem(group + "/" + name, n, components) << "</Attribute>\n";
    x << "    </Grid>\n";
  }
  x << "  </Grid>\n</Domain>\n</Xdmf>\n";
  writeAtomically(run_dir_ / (std::string(kFields) + ".xdmf"), x.str());
}

}  // namespace obm::pd

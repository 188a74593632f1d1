#include "formation/io/run_files.hpp"

#include <fcntl.h>
#include <pwd.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <span>
#include <sstream>
#include <unordered_map>

#include "formation/core/angles.hpp"
#include "formation/core/validation.hpp"
#include "formation/io/run_output.hpp"
#include "formation/planning/plan_work.hpp"

namespace formation::io {

namespace fs = std::filesystem;

std::size_t output_stride(const OutputParams& output, double dt) {
  if (output.rate <= 0.0) return 1;
  return std::max<std::size_t>(1, static_cast<std::size_t>(std::lround(1.0 / (output.rate * dt))));
}

std::vector<bool> output_robots(const OutputParams& output, const Plan& plan) {
  const std::vector<std::string>& names = output.robots;
  if (names.empty()) return {};
  std::vector<bool> chosen(plan.robots.size(), false);
  std::unordered_map<std::string, std::size_t> index;
  for (std::size_t r = 0; r < plan.robots.size(); ++r) index.emplace(plan.robots[r].name, r);
  for (std::size_t i = 0; i < names.size(); ++i) {
    const auto found = index.find(names[i]);
    if (found == index.end()) {
      throw ParameterError("output.robots[" + std::to_string(i) + "]", names[i] + " is not a robot of the formation");
    }
    chosen[found->second] = true;
  }
  return chosen;
}

namespace {

// Refuses a CSV of `samples` samples (plan samples or run steps) of `robots` robots at `stride` beyond
// kMaxCsvRows; the last sample is always written.
void require_rows(const std::string& file, double samples, std::size_t stride, double robots) {
  const double written = (std::ceil(samples / static_cast<double>(stride)) + 1.0) * robots;
  if (written > kMaxCsvRows) {
    throw ParameterError("output.rate", file + " would hold " + format_value(written) + " rows (limit " +
                                            format_value(kMaxCsvRows) +
                                            "); set a lower output.rate or list output.robots");
  }
}

void require_rows(double dt, double plan_duration, double run_end, std::size_t stride, double robots) {
  require_rows("plan.csv", std::floor(plan_duration / dt) + 2.0, stride, robots);
  require_rows("robots.csv", std::ceil(run_end / dt) + 1.0, stride, robots);
}

}  // namespace

RowSelection row_selection(const OutputParams& output, const Scenario& scenario, const Plan& plan) {
  RowSelection rows{output_stride(output, scenario.sim.dt), output_robots(output, plan)};
  const double robots = rows.robots.empty()
                            ? static_cast<double>(plan.robots.size())
                            : static_cast<double>(std::count(rows.robots.begin(), rows.robots.end(), true));
  require_rows(scenario.sim.dt, plan.leader.duration(), run_duration(scenario, plan), rows.stride, robots);
  return rows;
}

void check_before_planning(const ScenarioFile& file, double max_samples, bool run) {
  file.validate();
  const Scenario& scenario = file.scenario;
  const std::vector<FollowerSpec> followers = formation_followers(scenario.formation);
  const std::size_t robots = followers.size() + 1;
  const double plan_duration = unscaled_duration(scenario.planning(max_samples));
  require_pass_budget(scenario.planning(max_samples), plan_duration, followers,
                      scenario.leader.time_scaling == TimeScaling::automatic, 0.0, "sim.dt", "sampling the plan");
  const double run_end = run_duration_before_planning(scenario);
  const double selected =
      file.output.robots.empty() ? static_cast<double>(robots) : static_cast<double>(file.output.robots.size());
  require_rows(scenario.sim.dt, plan_duration, run_end, output_stride(file.output, scenario.sim.dt), selected);
  if (!run) return;
  const double robot_steps = (std::floor(run_end / scenario.sim.dt) + 2.0) * static_cast<double>(robots);
  if (!(robot_steps <= max_samples)) {
    throw ParameterError(scenario.sim.duration ? "sim.duration" : "sim.dt",
                         "a run of " + format_value(run_end) + " s in steps of " + format_value(scenario.sim.dt) +
                             " s for " + std::to_string(robots) + " robots would need " + format_value(robot_steps) +
                             " samples (limit " + format_value(max_samples) + ", raise it with --max-samples)");
  }
}

OutputFiles plan_files(const Plan& plan, const RowSelection& rows) {
  std::ostringstream csv;
  write_plan_csv(csv, plan, rows);
  const nlohmann::json json = plan_to_json(plan);
  require_finite_json(json, "plan.json");
  return {{"plan.json", json.dump(2) + "\n"}, {"plan.csv", csv.str()}};
}

OutputFiles::value_type summary_file(const RunSummary& summary) {
  const nlohmann::json json = summary_to_json(summary);
  require_finite_json(json, "summary.json");
  return {"summary.json", json.dump(2) + "\n"};
}

OutputFiles run_files(const Plan& plan, std::string robots_csv, const RunSummary& summary, const RowSelection& rows) {
  OutputFiles files = plan_files(plan, rows);
  files.emplace_back("robots.csv", std::move(robots_csv));
  files.push_back(summary_file(summary));
  return files;
}

namespace {

/// Marks a stage that its owner (not the writer) commits; removed by commit().
constexpr std::string_view kStageMarker = ".formation-stage";

constexpr std::string_view kMarkerText =
    "This folder is the output of a formation command (formation plan, run or launch).\n"
    "The next such command into this folder replaces it whole.\n";

[[noreturn]] void refuse(const fs::path& out_dir, const std::string& reason) {
  throw OutputError("--out " + out_dir.string() + ": " + reason);
}

/// Absolute, with every existing part's symbolic links resolved, `.` and `..` removed and no trailing
/// separator.
fs::path resolve(const fs::path& path) {
  std::error_code error;
  fs::path absolute = fs::absolute(path, error);
  if (error) absolute = path;
  fs::path resolved = fs::weakly_canonical(absolute, error);
  if (error) resolved = absolute;
  resolved = resolved.lexically_normal();
  if (resolved.filename().empty() && resolved != resolved.root_path()) resolved = resolved.parent_path();
  return resolved;
}

/// `inner` is `outer` or lies inside it; both resolved.
bool within(const fs::path& inner, const fs::path& outer) {
  auto i = inner.begin();
  for (auto o = outer.begin(); o != outer.end(); ++o, ++i) {
    if (i == inner.end() || *i != *o) return false;
  }
  return true;
}

bool exists_entry(const fs::path& path) {
  std::error_code error;
  return fs::symlink_status(path, error).type() != fs::file_type::not_found;
}

/// $HOME, the user's home in the password database, /root and every folder in /home. (The whole
/// password database is not enumerated: on a networked directory that can take long.)
std::vector<fs::path> home_folders() {
  std::vector<fs::path> homes{"/root"};
  if (const char* home = std::getenv("HOME"); home != nullptr && *home != '\0') homes.emplace_back(home);
  if (const passwd* entry = getpwuid(::geteuid());
      entry != nullptr && entry->pw_dir != nullptr && *entry->pw_dir != '\0') {
    homes.emplace_back(entry->pw_dir);
  }
  std::error_code error;
  for (const fs::directory_entry& entry : fs::directory_iterator("/home", error)) {
    if (entry.is_directory(error)) homes.push_back(entry.path());
  }
  return homes;
}

/// An existing folder that a command may replace: empty, or marked as a formation output. A folder
/// that merely holds files of the same names (summary.json, logs/*.log) may be the user's own.
/// Empty when it may; else why not.
std::string why_not_replaceable(const fs::path& dir) {
  std::error_code error;
  if (!fs::is_directory(fs::status(dir, error))) return "exists and is not a folder";
  fs::directory_iterator entries(dir, error);
  if (error) return "cannot be read: " + error.message();
  if (entries == fs::directory_iterator{}) return {};
  if (fs::is_regular_file(dir / kOutputMarker, error)) return {};
  return "holds files that are not a formation output (it has no " + std::string(kOutputMarker) +
         " marker); choose an empty or new folder";
}

/// Writes `text` into `file` and flushes it to the disk. Throws OutputError naming `shown`.
void write_text(const fs::path& file, std::string_view text, const std::string& shown) {
  const int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (fd < 0) throw OutputError(shown + ": cannot be written: " + std::strerror(errno));
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int code = errno;
      ::close(fd);
      throw OutputError(shown + ": write failed: " + std::strerror(code));
    }
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0 && errno != EINVAL) {
    const int code = errno;
    ::close(fd);
    throw OutputError(shown + ": write failed: " + std::strerror(code));
  }
  if (::close(fd) != 0) throw OutputError(shown + ": write failed: " + std::strerror(errno));
}

void sync_folder(const fs::path& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  static_cast<void>(::fsync(fd));
  ::close(fd);
}

/// Removes the stages `.NAME.tmp-<pid>[-n]` and set-aside folders `.NAME.old-<pid>` in `parent` that a
/// process which no longer exists left behind (killed while it wrote), when they hold a marker.
void remove_abandoned_stages(const fs::path& parent, const std::string& name) {
  std::error_code error;
  for (const fs::directory_entry& entry : fs::directory_iterator(parent, error)) {
    const std::string entry_name = entry.path().filename().string();
    std::string_view rest = entry_name;
    const std::string stage_prefix = "." + name + ".tmp-";
    const std::string old_prefix = "." + name + ".old-";
    if (rest.starts_with(stage_prefix)) {
      rest.remove_prefix(stage_prefix.size());
    } else if (rest.starts_with(old_prefix)) {
      rest.remove_prefix(old_prefix.size());
    } else {
      continue;
    }
    const std::string_view pid_text = rest.substr(0, rest.find('-'));
    if (pid_text.empty() || pid_text.size() > 9 || pid_text.find_first_not_of("0123456789") != std::string_view::npos)
      continue;
    const pid_t pid = static_cast<pid_t>(std::stol(std::string(pid_text)));
    if (pid <= 0 || pid == ::getpid() || ::kill(pid, 0) == 0 || errno != ESRCH) continue;
    std::error_code kind;
    if (!entry.is_directory(kind) || entry.is_symlink(kind)) continue;
    if (!fs::is_regular_file(entry.path() / kOutputMarker, kind) &&
        !fs::is_regular_file(entry.path() / kStageMarker, kind)) {
      continue;
    }
    fs::remove_all(entry.path(), kind);
  }
}

std::vector<std::string> write_into(const fs::path& dir, const fs::path& shown_dir, const OutputFiles& files) {
  std::vector<std::string> names;
  for (const auto& [name, text] : files) {
    names.push_back((shown_dir / name).string());
    write_text(dir / name, text, names.back());
  }
  return names;
}

}  // namespace

void check_output_dir(const fs::path& out_dir, const fs::path& scenario_file) {
  const fs::path dir = resolve(out_dir);
  if (dir == dir.root_path()) refuse(out_dir, "is the root folder; choose an empty or new folder");
  for (const fs::path& home : home_folders()) {
    if (!exists_entry(home)) continue;
    const fs::path resolved_home = resolve(home);
    if (resolved_home == dir) refuse(out_dir, "is a home folder; choose an empty or new folder");
    if (within(resolved_home, dir))
      refuse(out_dir, "holds the home folder " + home.string() + "; choose an empty or new folder");
  }
  std::error_code error;
  const fs::path cwd = fs::current_path(error);
  if (!error) {
    const fs::path working = resolve(cwd);
    if (working == dir) refuse(out_dir, "is the working folder; choose an empty or new folder");
    if (within(working, dir))
      refuse(out_dir, "holds the working folder " + cwd.string() + "; choose an empty or new folder");
  }
  if (!scenario_file.empty()) {
    const fs::path scenario = resolve(scenario_file);
    if (scenario == dir) refuse(out_dir, "is the scenario file; choose an empty or new folder");
    if (scenario.parent_path() == dir) {
      refuse(out_dir,
             "is the folder of the scenario file " + scenario_file.string() + "; choose an empty or new folder");
    }
    if (within(scenario, dir))
      refuse(out_dir, "holds the scenario file " + scenario_file.string() + "; choose an empty or new folder");
  }
  if (exists_entry(dir)) {
    if (const std::string why = why_not_replaceable(dir); !why.empty()) refuse(out_dir, why);
    // A folder is replaced by a rename, which a mount point does not allow.
    struct stat own {};
    struct stat parent {};
    if (::stat(dir.c_str(), &own) == 0 && ::stat(dir.parent_path().c_str(), &parent) == 0 &&
        own.st_dev != parent.st_dev) {
      refuse(out_dir, "is a mount point, which cannot be replaced whole; choose a folder inside it");
    }
  }
  fs::path ancestor = dir.parent_path();
  while (!exists_entry(ancestor) && ancestor != ancestor.parent_path()) ancestor = ancestor.parent_path();
  if (!fs::is_directory(ancestor, error))
    refuse(out_dir, "cannot be created: " + ancestor.string() + " is not a folder");
  if (::access(ancestor.c_str(), W_OK | X_OK) != 0) {
    refuse(out_dir, "cannot be written: " + ancestor.string() + ": " + std::strerror(errno));
  }
}

void check_record_file(const fs::path& record, const fs::path& out_dir, const fs::path& scenario_file) {
  const auto refuse_record = [&record](const std::string& reason) {
    throw OutputError("--record " + record.string() + ": " + reason);
  };
  const fs::path file = resolve(record);
  std::error_code error;
  const fs::file_status status = fs::status(file, error);
  if (fs::exists(status) && !fs::is_regular_file(status)) {
    refuse_record(fs::is_directory(status) ? "is a folder; name a .mcap file"
                                           : "is not a regular file; name a .mcap file");
  }
  if (!scenario_file.empty() && fs::exists(status) && fs::equivalent(file, resolve(scenario_file), error)) {
    refuse_record("is the scenario file");
  }
  if (!out_dir.empty()) {
    const fs::path out = resolve(out_dir);
    if (file == out) refuse_record("is the output folder --out " + out_dir.string());
    if (within(file, out)) {
      refuse_record("is inside the output folder --out " + out_dir.string() +
                    ", which the run replaces whole; record beside it");
    }
  }
  const fs::path folder = file.parent_path();
  if (!fs::is_directory(folder, error)) refuse_record("cannot be created: " + folder.string() + " is not a folder");
  if (::access(folder.c_str(), W_OK | X_OK) != 0)
    refuse_record("cannot be created: " + folder.string() + ": " + std::strerror(errno));
  if (fs::exists(status) && ::access(file.c_str(), W_OK) != 0)
    refuse_record("cannot be written: " + std::string(std::strerror(errno)));
}

StagedFile::StagedFile(fs::path file)
    : file_(std::move(file)),
      path_(resolve(file_).parent_path() / ("." + file_.filename().string() + ".tmp-" + std::to_string(::getpid()))) {}

StagedFile::~StagedFile() {
  if (committed_) return;
  std::error_code ignored;
  fs::remove(path_, ignored);
}

void StagedFile::commit() {
  std::error_code error;
  fs::rename(path_, file_, error);
  if (error) throw OutputError(file_.string() + ": cannot be put in place: " + error.message());
  committed_ = true;
}

OutputStage::OutputStage(fs::path out_dir) : out_dir_(std::move(out_dir)), target_(resolve(out_dir_)) {
  try {
    const fs::path parent = target_.parent_path();
    std::vector<fs::path> missing;
    for (fs::path p = parent; !exists_entry(p) && p != p.parent_path(); p = p.parent_path()) missing.push_back(p);
    for (auto p = missing.rbegin(); p != missing.rend(); ++p) {
      std::error_code error;
      if (fs::create_directory(*p, error)) {
        created_parents_.push_back(*p);
      } else if (error) {
        refuse(out_dir_, "cannot create " + p->string() + ": " + error.message());
      }
    }
    remove_abandoned_stages(parent, target_.filename().string());
    const std::string base = "." + target_.filename().string() + ".tmp-" + std::to_string(::getpid());
    for (int n = 0;; ++n) {
      path_ = parent / (n == 0 ? base : base + "-" + std::to_string(n));
      std::error_code error;
      if (fs::create_directory(path_, error)) break;
      if (error || n == 100) {
        path_.clear();
        refuse(out_dir_, "cannot create a folder in " + parent.string() + ": " +
                             (error ? error.message() : std::string("too many left-over temporary folders")));
      }
    }
    write_text(path_ / kOutputMarker, kMarkerText, (path_ / kOutputMarker).string());
    write_text(path_ / kStageMarker, std::to_string(::getpid()) + "\n", (path_ / kStageMarker).string());
  } catch (...) {
    std::error_code error;
    if (!path_.empty()) fs::remove_all(path_, error);
    for (auto p = created_parents_.rbegin(); p != created_parents_.rend(); ++p) fs::remove(*p, error);
    throw;
  }
}

OutputStage::OutputStage(fs::path stage_dir, Joined)
    : out_dir_(stage_dir), target_(resolve(stage_dir)), path_(std::move(stage_dir)), owned_(false) {}

OutputStage::~OutputStage() {
  if (committed_ || !owned_) return;
  std::error_code error;
  fs::remove_all(path_, error);
  for (auto p = created_parents_.rbegin(); p != created_parents_.rend(); ++p) fs::remove(*p, error);
}

const std::vector<std::string>& OutputStage::write(const OutputFiles& files) {
  const std::vector<std::string> written = write_into(path_, out_dir_, files);
  files_.insert(files_.end(), written.begin(), written.end());
  return files_;
}

StreamedFile::StreamedFile(OutputStage& stage, const std::string& name, const fs::path& shown_dir)
    : path_(stage.path() / name), shown_((shown_dir / name).string()), out_(path_, std::ios::binary | std::ios::trunc) {
  if (!out_) throw OutputError(shown_ + ": cannot be written: " + std::strerror(errno));
  stage.files_.push_back(shown_);
}

void StreamedFile::close() {
  out_.close();
  if (out_.fail()) throw OutputError(shown_ + ": write failed");
  // The stream has no descriptor to sync; any descriptor of the file flushes its data.
  const int fd = ::open(path_.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0 || (::fsync(fd) != 0 && errno != EINVAL)) {
    const int code = errno;
    if (fd >= 0) ::close(fd);
    throw OutputError(shown_ + ": write failed: " + std::strerror(code));
  }
  ::close(fd);
}

void OutputStage::commit() {
  if (committed_ || !owned_) return;
  std::error_code error;
  fs::remove(path_ / kStageMarker, error);
  sync_folder(path_);
  const fs::path parent = target_.parent_path();
  const auto failed = [&](const std::string& what, int code) {
    refuse(out_dir_, what + ": " + std::strerror(code) + "; left as it was");
  };
  if (exists_entry(target_)) {
    // Checked again: it may have changed while the files were computed.
    if (const std::string why = why_not_replaceable(target_); !why.empty()) refuse(out_dir_, why + "; left as it was");
    fs::path old = path_;  // after the exchange, the stage's name holds the old folder
    if (::renameat2(AT_FDCWD, path_.c_str(), AT_FDCWD, target_.c_str(), RENAME_EXCHANGE) != 0) {
      if (errno != EINVAL && errno != ENOSYS && errno != ENOTSUP) failed("cannot be replaced", errno);
      // A file system without an atomic exchange: the old folder aside, then the new one in.
      old = parent / ("." + target_.filename().string() + ".old-" + std::to_string(::getpid()));
      if (::rename(target_.c_str(), old.c_str()) != 0) failed("cannot be replaced", errno);
      if (::rename(path_.c_str(), target_.c_str()) != 0) {
        const int code = errno;
        static_cast<void>(::rename(old.c_str(), target_.c_str()));
        failed("cannot be replaced", code);
      }
    }
    committed_ = true;
    fs::remove_all(old, error);
  } else {
    if (::renameat2(AT_FDCWD, path_.c_str(), AT_FDCWD, target_.c_str(), RENAME_NOREPLACE) != 0) {
      if (errno != EINVAL && errno != ENOSYS && errno != ENOTSUP) failed("cannot be created", errno);
      if (::rename(path_.c_str(), target_.c_str()) != 0) failed("cannot be created", errno);
    }
    committed_ = true;
  }
  sync_folder(parent);
}

bool is_output_stage(const fs::path& dir) {
  std::error_code error;
  return fs::is_regular_file(dir / kStageMarker, error);
}

std::unique_ptr<OutputStage> open_output_stage(const fs::path& out_dir) {
  if (is_output_stage(out_dir)) return std::make_unique<OutputStage>(out_dir, OutputStage::Joined{});
  check_output_dir(out_dir);
  return std::make_unique<OutputStage>(out_dir);
}

std::vector<std::string> write_output_files(const fs::path& out_dir, const OutputFiles& files) {
  const std::unique_ptr<OutputStage> stage = open_output_stage(out_dir);
  std::vector<std::string> names = stage->write(files);
  stage->commit();
  return names;
}

std::string path_list(const std::vector<std::string>& paths) {
  std::string list;
  for (const std::string& path : paths) list += (list.empty() ? "" : ", ") + path;
  return list;
}

void write_plan_files(OutputStage& stage, const Plan& plan, const RowSelection& rows) {
  const nlohmann::json json = plan_to_json(plan);
  require_finite_json(json, "plan.json");
  static_cast<void>(stage.write({{"plan.json", json.dump(2) + "\n"}}));
  StreamedFile csv(stage, "plan.csv", stage.shown_dir());
  write_plan_csv(csv.stream(), plan, rows);
  csv.close();
}

namespace {
constexpr std::size_t kPrintedRobots = 20;  // robots and pairs printed in full; the files list all
}  // namespace

void print_plan_summary(const Plan& plan, std::ostream& out) {
  const auto& profile = plan.profile();
  out.setf(std::ios::fixed);
  out.precision(2);
  out << "path: " << to_string(plan.path().kind()) << ", " << plan.leader.arc().length() << " m\n"
      << "profile: " << to_string(profile.kind()) << ", accelerate to " << profile.peak_speed() << " m/s by "
      << profile.accel_time() << " s, decelerate from " << profile.cruise_end() << " s, stop at " << profile.duration()
      << " s\n";
  if (plan.time_scaling.applied) {
    out << "time scaling: the leader slows where a robot would break a limit; " << plan.time_scaling.original_duration_s
        << " s -> " << profile.duration() << " s (+" << profile.duration() - plan.time_scaling.original_duration_s
        << " s)\n";
  }
  if (plan.robots.size() > 1) {
    out << "closest approach: " << plan.closest.a << " and " << plan.closest.b << ", " << plan.closest.distance_m
        << " m at t = " << plan.closest.time_s << " s (minimum " << plan.params.robot.min_separation << " m)\n";
  }
  // With obstacles: the robot whose footprint keeps the least room, and every robot that keeps too little.
  const RobotPlan* tightest = nullptr;
  for (const auto& robot : plan.robots) {
    if (robot.clearance && (!tightest || robot.clearance->least.clearance_m < tightest->clearance->least.clearance_m))
      tightest = &robot;
  }
  if (tightest) {
    const ClearancePoint& least = tightest->clearance->least;
    out << "least clearance: " << tightest->name << ", " << least.clearance_m << " m from " << least.to
        << " at t = " << least.time_s << " s (minimum robot.clearance " << plan.params.robot.clearance << " m)\n";
  }
  std::size_t shown = 0;
  for (const auto& robot : plan.robots) {
    // Every infeasible robot, and the first few others: a swarm's list is in plan.json.
    const bool refused = !robot.feasible() || (robot.clearance && robot.clearance->breach);
    if (!refused && ++shown > kPrintedRobots) continue;
    out << "  " << robot.name << ": max speed " << robot.max_speed << " m/s, max wheel speed " << robot.max_wheel_speed
        << " m/s (limit " << plan.params.robot.max_wheel_speed << ")" << (refused ? ", INFEASIBLE\n" : ", feasible\n");
    for (const auto& violation : robot.violations) out << "    " << violation.describe(robot.name) << "\n";
    if (robot.clearance && robot.clearance->breach) {
      out << "    " << robot.clearance->describe(robot.name, plan.params.robot.radius + plan.params.robot.clearance)
          << "\n";
    }
  }
  if (shown > kPrintedRobots)
    out << "  ... and " << shown - kPrintedRobots << " more feasible robots (plan.json lists all)\n";
}

void print_run_summary(const RunSummary& summary, std::ostream& out) {
  out.setf(std::ios::fixed);
  out.precision(3);
  out << "run: " << summary.duration_s << " s simulated; formation distance error RMS " << summary.formation_rms_error_m
      << " m\n";
  const auto more = [&out](std::size_t count, const char* what) {
    if (count > kPrintedRobots)
      out << "  ... and " << count - kPrintedRobots << " more " << what << " (summary.json lists all)\n";
  };
  for (const auto& robot : std::span(summary.robots).first(std::min(summary.robots.size(), kPrintedRobots))) {
    out << "  " << robot.name << ": tracking RMSE " << robot.position_rmse_m << " m (max " << robot.position_max_m
        << "), UWB RMSE " << robot.uwb_rmse_m << " m, estimate RMSE " << robot.estimate_rmse_m << " m\n";
  }
  more(summary.robots.size(), "robots");
  for (const auto& pair : std::span(summary.pairs).first(std::min(summary.pairs.size(), kPrintedRobots))) {
    out << "  distance " << pair.a << "-" << pair.b << " (" << pair.desired_m << " m): RMS error " << pair.rms_error_m
        << " m, max " << pair.max_error_m << " m\n";
  }
  more(summary.pairs.size(), "pairs");
  for (const ProximityEvents* events : {&summary.near_misses, &summary.collisions}) {
    if (events->count == 0) continue;
    const bool collision = events == &summary.collisions;
    out << "  " << events->count << (collision ? " collisions" : " near misses") << " (closer than " << events->limit_m
        << " m)";
    if (!events->events.empty()) {
      const ProximityEvent& first = events->events.front();
      out << ", the first " << first.a << "-" << first.b << " at t = " << first.time_s << " s, " << first.closest_m
          << " m";
    }
    out << "\n";
  }
  if (const auto& obstacles = summary.obstacles) {
    out << "  obstacles: " << obstacles->collisions.count << " collisions (closer than robot.radius "
        << obstacles->collisions.limit_m << " m); least clearance " << obstacles->robot << ", "
        << obstacles->clearance_m << " m from " << obstacles->to << " at t = " << obstacles->time_s << " s\n";
  }
  const StepResponseSet& responses = summary.step_responses;
  out << "  wheel steps, steady-state error with/without PID: linear "
      << responses.linear_pid.metrics.steady_state_error << " / "
      << responses.linear_feedforward.metrics.steady_state_error << " m/s, angular "
      << rad_to_deg(responses.angular_pid.metrics.steady_state_error) << " / "
      << rad_to_deg(responses.angular_feedforward.metrics.steady_state_error) << " deg/s\n";
  for (const auto& fault : summary.faults) {
    out << "  fault at " << fault.time_s << " s: " << fault.description << ": ";
    if (fault.recovery_time_s) {
      out << "recovered in " << *fault.recovery_time_s << " s\n";
    } else {
      out << "did not recover\n";
    }
  }
}

}  // namespace formation::io

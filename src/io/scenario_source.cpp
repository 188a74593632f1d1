// The file-safety read of a scenario (regular files only, size-limited, never blocking) and the census of
// its YAML (node count, aliases included, and a single document) before any node is built.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>

#include <cerrno>
#include <cstring>
#include <sstream>
#include <string>

#include "scenario_reader.hpp"

namespace formation::io::detail {
namespace {

// A streaming pass over the text before any node is built: counts the nodes (refused beyond
// kMaxScenarioNodes, where the limit is crossed) and refuses a second document, even an empty one
// after a trailing `---`, which YAML::Load would silently drop.
class Census : public YAML::EventHandler {
 public:
  explicit Census(const std::string& source) : source_(source) {}

  void OnDocumentStart(const YAML::Mark& mark) override {
    if (++documents_ > 1) {
      throw ScenarioError(source_, mark.line + 1, "",
                          "a second YAML document (after the first one's end, `---` or `...`) is not read: a "
                          "scenario file holds one document");
    }
  }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark& mark, YAML::anchor_t /*anchor*/) override { node(mark); }
  void OnAlias(const YAML::Mark& mark, YAML::anchor_t /*anchor*/) override { node(mark); }
  void OnScalar(const YAML::Mark& mark, const std::string& /*tag*/, YAML::anchor_t /*anchor*/,
                const std::string& /*value*/) override {
    node(mark);
  }
  void OnSequenceStart(const YAML::Mark& mark, const std::string& /*tag*/, YAML::anchor_t /*anchor*/,
                       YAML::EmitterStyle::value /*style*/) override {
    node(mark);
  }
  void OnSequenceEnd() override {}
  void OnMapStart(const YAML::Mark& mark, const std::string& /*tag*/, YAML::anchor_t /*anchor*/,
                  YAML::EmitterStyle::value /*style*/) override {
    node(mark);
  }
  void OnMapEnd() override {}

 private:
  void node(const YAML::Mark& mark) {
    if (++nodes_ > kMaxScenarioNodes) {
      throw ScenarioError(source_, mark.line + 1, "",
                          "more than " + std::to_string(kMaxScenarioNodes) +
                              " YAML nodes (values, lists and mappings): no scenario is that large (limit " +
                              std::to_string(kMaxScenarioNodes) + ")");
    }
  }

  const std::string& source_;
  int documents_{0};
  std::size_t nodes_{0};
};

std::string file_type_name(std::filesystem::file_type type) {
  switch (type) {
    case std::filesystem::file_type::directory: return "a directory";
    case std::filesystem::file_type::character: return "a character device";
    case std::filesystem::file_type::block: return "a block device";
    case std::filesystem::file_type::fifo: return "a FIFO";
    case std::filesystem::file_type::socket: return "a socket";
    case std::filesystem::file_type::symlink: return "a symbolic link";
    default: return "of an unknown type";
  }
}

std::filesystem::file_type file_type_of(mode_t mode) {
  if (S_ISREG(mode)) return std::filesystem::file_type::regular;
  if (S_ISDIR(mode)) return std::filesystem::file_type::directory;
  if (S_ISCHR(mode)) return std::filesystem::file_type::character;
  if (S_ISBLK(mode)) return std::filesystem::file_type::block;
  if (S_ISFIFO(mode)) return std::filesystem::file_type::fifo;
  if (S_ISSOCK(mode)) return std::filesystem::file_type::socket;
  return std::filesystem::file_type::unknown;
}

std::string too_large(std::uintmax_t bytes) {
  return "the file is " + std::to_string(bytes) + " bytes (limit " + std::to_string(kMaxScenarioFileBytes) + ")";
}

}  // namespace

// The file's one document, after the census.
YAML::Node load_document(const std::string& text, const std::string& source) {
  try {
    std::istringstream stream(text);
    YAML::Parser parser(stream);
    Census census(source);
    while (parser.HandleNextDocument(census)) {
    }
    return YAML::Load(text);
  } catch (const YAML::ParserException& error) {
    throw ScenarioError(source, error.mark.line + 1, "", "malformed YAML: " + error.msg);
  }
}

// The text of a scenario file: a regular file of at most kMaxScenarioFileBytes. Its type and size are
// checked before it is opened, so that a FIFO is never opened (opening one blocks until a writer
// comes) and /dev/zero never read; opened without blocking and checked again on the open descriptor,
// in case the path was replaced in between; read to at most one byte past the limit.
std::string read_scenario_file(const std::filesystem::path& file) {
  const std::string name = file.string();
  std::error_code error;
  const std::filesystem::file_status status = std::filesystem::status(file, error);
  if (error) throw ScenarioError(name, 0, "", "cannot open the scenario file: " + error.message());
  if (!std::filesystem::is_regular_file(status)) {
    throw ScenarioError(name, 0, "", "not a regular file (" + file_type_name(status.type()) + ")");
  }
  const std::uintmax_t size = std::filesystem::file_size(file, error);
  if (error) throw ScenarioError(name, 0, "", "cannot open the scenario file: " + error.message());
  if (size > kMaxScenarioFileBytes) throw ScenarioError(name, 0, "", too_large(size));

  const int fd = ::open(name.c_str(), O_RDONLY | O_NONBLOCK | O_NOCTTY | O_CLOEXEC);
  if (fd < 0) throw ScenarioError(name, 0, "", std::string("cannot open the scenario file: ") + std::strerror(errno));
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat opened {};
  if (::fstat(fd, &opened) != 0)
    throw ScenarioError(name, 0, "", std::string("cannot read the scenario file: ") + std::strerror(errno));
  if (!S_ISREG(opened.st_mode)) {
    throw ScenarioError(name, 0, "", "not a regular file (" + file_type_name(file_type_of(opened.st_mode)) + ")");
  }
  if (static_cast<std::uintmax_t>(opened.st_size) > kMaxScenarioFileBytes) {
    throw ScenarioError(name, 0, "", too_large(static_cast<std::uintmax_t>(opened.st_size)));
  }
  std::string text;
  char buffer[65536];
  for (;;) {
    const ssize_t got = ::read(fd, buffer, sizeof buffer);
    if (got < 0) {
      if (errno == EINTR) continue;
      throw ScenarioError(name, 0, "", std::string("cannot read the scenario file: ") + std::strerror(errno));
    }
    if (got == 0) break;
    text.append(buffer, static_cast<std::size_t>(got));
    if (text.size() > kMaxScenarioFileBytes) throw ScenarioError(name, 0, "", too_large(text.size()));  // it grew
  }
  return text;
}

}  // namespace formation::io::detail

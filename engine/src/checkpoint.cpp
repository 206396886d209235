#include "dilatancy/io/checkpoint.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <span>

#include "dilatancy/core/error.hpp"
#include "dilatancy/core/json_writer.hpp"
#include "dilatancy/io/h5_file.hpp"

namespace dilatancy::io {

namespace {

/// Owns a POSIX file descriptor (the one C resource here that h5_file.hpp does not cover).
class Descriptor {
 public:
  explicit Descriptor(const std::filesystem::path& path) noexcept
      : fd_(::open(path.c_str(), O_RDONLY | O_CLOEXEC)) {}
  Descriptor(const Descriptor&) = delete;
  Descriptor& operator=(const Descriptor&) = delete;
  ~Descriptor() {
    if (fd_ >= 0) ::close(fd_);
  }
  [[nodiscard]] int get() const noexcept { return fd_; }

 private:
  int fd_;
};

void require_key(const std::filesystem::path& path, std::string_view key) {
  // HDF5 reads '/' as a path separator and "." as the group itself.
  if (key.empty() || key == "." || key.find('/') != std::string_view::npos)
    throw core::IoError(path.string() + ": cannot store checkpoint entry '" + std::string(key) +
                        "' (keys must be non-empty and contain no '/')");
}

}  // namespace

void sync_to_disk(const std::filesystem::path& path) {
  const Descriptor fd(path);
  if (fd.get() < 0 || ::fsync(fd.get()) != 0)
    throw core::IoError(path.string() + ": cannot sync to disk: " + std::strerror(errno));
}

void write_checkpoint(const std::filesystem::path& path, const Checkpoint& c) {
  // Everything that can be refused is checked before NAME.tmp exists.
  for (const auto& [key, text] : c.texts) require_key(path, key);
  for (const auto& [key, value] : c.integers)
    if (key.empty()) require_key(path, key);  // attribute names are flat: '/' is allowed
  for (const auto& [key, values] : c.arrays) {
    require_key(path, key);
    for (std::size_t i = 0; i < values.size(); ++i)
      if (!std::isfinite(values[i]))
        throw core::NumericalError(path.string() + ": checkpoint array '" + key + "' holds " +
                                   core::format_double(values[i]) + " at index " +
                                   std::to_string(i) +
                                   "; refusing to checkpoint a non-finite state");
  }
  const std::filesystem::path tmp = path.string() + ".tmp";
  // A failed write (a full disk) removes NAME.tmp, freeing its space; NAME, the previous
  // checkpoint, is not touched until the rename.
  struct RemoveUnlessRenamed {
    const std::filesystem::path& file;
    bool renamed = false;
    ~RemoveUnlessRenamed() {
      std::error_code ec;
      if (!renamed) std::filesystem::remove(file, ec);
    }
  } cleanup{tmp};
  {
    H5File file = H5File::create(tmp);
    {
      const H5Group root = file.root();
      root.attribute("kind", kCheckpointKind);
      const H5Group arrays = root.create_group("arrays");
      for (const auto& [key, values] : c.arrays)
        arrays.write(key, std::span<const double>(values), {"", "checkpointed array"});
      const H5Group integers = root.create_group("integers");
      for (const auto& [key, value] : c.integers) integers.attribute(key, value);
      const H5Group texts = root.create_group("texts");
      for (const auto& [key, text] : c.texts) {
        // Bytes, not a string attribute: no 64 KiB attribute limit, embedded NULs survive.
        const auto* bytes = reinterpret_cast<const std::uint8_t*>(text.data());
        texts.write(key, std::span<const std::uint8_t>(bytes, text.size()),
                    {"", "checkpointed text"});
      }
    }
    file.close();
  }
  sync_to_disk(tmp);
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec)
    throw core::IoError(path.string() + ": cannot move the new checkpoint into place: " +
                        ec.message());
  cleanup.renamed = true;
  // The rename itself lives in the folder: sync it too, or a power cut may undo it.
  sync_to_disk(path.has_parent_path() ? path.parent_path() : std::filesystem::path("."));
}

Checkpoint read_checkpoint(const std::filesystem::path& path) {
  const H5File file = H5File::open_read(path);
  const H5Group root = file.root();
  if (!root.has_attribute("kind") || root.read_string_attribute("kind") != kCheckpointKind)
    throw core::ConfigError(path.string() + ": not a dilatancy checkpoint (expected kind = " +
                            std::string(kCheckpointKind) + ")");
  Checkpoint c;
  const H5Group arrays = root.open_group("arrays");
  for (const auto& key : arrays.member_names()) {
    c.arrays[key] = arrays.read_doubles(key);
    // The writer refuses non-finite states; one here was damaged afterwards.
    const auto& values = c.arrays[key];
    for (std::size_t i = 0; i < values.size(); ++i)
      if (!std::isfinite(values[i]))
        throw core::ConfigError(path.string() + ": array '" + key + "' holds " +
                                core::format_double(values[i]) + " at index " + std::to_string(i) +
                                ": a checkpoint holds finite numbers only (damaged file?)");
  }
  const H5Group integers = root.open_group("integers");
  for (const auto& key : integers.attribute_names())
    c.integers[key] = integers.read_int64_attribute(key);
  const H5Group texts = root.open_group("texts");
  for (const auto& key : texts.member_names()) {
    const auto bytes = texts.read_bytes(key);
    c.texts[key] = std::string(bytes.begin(), bytes.end());
  }
  return c;
}

}  // namespace dilatancy::io

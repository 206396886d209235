#pragma once
/// RAII over the HDF5 C API (STYLE P7): every hid_t is owned by exactly one Handle, so no
/// early return or exception can leak one. Only what the tools need: groups, fixed-size
/// datasets of doubles/integers with `unit` and `description` attributes, and scalar or
/// string attributes. Errors name the file and the object: IoError when writing fails,
/// ConfigError when an input file is not what its reader expects (missing, of the wrong type,
/// damaged), so that a bad input file is bad input (exit 2) like a bad flag.
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "dilatancy/core/fields.hpp"

namespace dilatancy::io {

/// Owns one HDF5 identifier and closes it with the matching H5?close.
class Handle {
 public:
  using hid = std::int64_t;
  using Closer = int (*)(hid);
  Handle() = default;
  Handle(hid id, Closer close) noexcept : id_(id), close_(close) {}
  Handle(Handle&& o) noexcept : id_(o.id_), close_(o.close_) { o.id_ = -1; }
  Handle& operator=(Handle&& o) noexcept;
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  ~Handle();
  [[nodiscard]] hid get() const noexcept { return id_; }
  [[nodiscard]] bool valid() const noexcept { return id_ >= 0; }
  /// Closes now and says whether HDF5 succeeded. Closing a dataset writes its cached chunks,
  /// so on the write path this is where a full disk shows; a destructor would swallow it.
  [[nodiscard]] bool close() noexcept;

 private:
  hid id_ = -1;
  Closer close_ = nullptr;
};

/// A dataset's meaning, stored as attributes next to its values.
struct DatasetInfo {
  std::string_view unit;         // e.g. "sigma1", "sqrt(sigma1/g)", "1" for dimensionless
  std::string_view description;  // one sentence: what the number is
};

class H5Group;

/// Element type of an extendible dataset (stored little-endian IEEE / two's complement).
enum class ElementType { f64, i64 };

/// An open HDF5 file. create() truncates; open_read() refuses a missing or non-HDF5 file.
class H5File {
 public:
  static H5File create(const std::filesystem::path& path);
  static H5File open_read(const std::filesystem::path& path);
  /// Opens an existing HDF5 file for appending; refuses a missing, non-HDF5 or damaged file
  /// with ConfigError naming it.
  static H5File open_read_write(const std::filesystem::path& path);

  [[nodiscard]] H5Group root() const;
  [[nodiscard]] const std::filesystem::path& path() const noexcept { return path_; }
  /// The file name that errors about this file's objects show (and path() returns), e.g. the
  /// run file a staging copy is made from.
  void name_in_messages(std::filesystem::path shown) { path_ = std::move(shown); }
  /// Flushes and closes; errors surface here rather than in a destructor.
  void close();

 private:
  H5File(std::filesystem::path path, Handle h) : path_(std::move(path)), file_(std::move(h)) {}
  std::filesystem::path path_;
  Handle file_;
};

class H5Group {
 public:
  H5Group(Handle h, std::string name, std::filesystem::path file)
      : group_(std::move(h)), name_(std::move(name)), file_(std::move(file)) {}

  [[nodiscard]] H5Group create_group(std::string_view name) const;
  [[nodiscard]] H5Group open_group(std::string_view name) const;
  [[nodiscard]] bool has(std::string_view name) const;

  /// Writes a row-major dataset of shape `dims` (empty dims = 1-D of values.size()).
  void write(std::string_view name, std::span<const double> values, const DatasetInfo& info,
             std::vector<std::uint64_t> dims = {}) const;
  void write(std::string_view name, std::span<const std::uint8_t> values,
             const DatasetInfo& info, std::vector<std::uint64_t> dims = {}) const;

  void write(std::string_view name, std::span<const std::int64_t> values,
             const DatasetInfo& info, std::vector<std::uint64_t> dims = {}) const;

  [[nodiscard]] std::vector<double> read_doubles(std::string_view name) const;
  [[nodiscard]] std::vector<std::int64_t> read_int64s(std::string_view name) const;
  [[nodiscard]] std::vector<std::uint8_t> read_bytes(std::string_view name) const;
  /// A 1-D dataset of variable-length UTF-8 strings (a table's text column); any bytes but NUL.
  void write_strings(std::string_view name, std::span<const std::string> values,
                     const DatasetInfo& info) const;
  /// A 1-D string dataset, variable-length or fixed-width (its null padding dropped);
  /// ConfigError naming the file and the dataset when it is not one.
  [[nodiscard]] std::vector<std::string> read_strings(std::string_view name) const;
  [[nodiscard]] std::vector<std::uint64_t> dims(std::string_view name) const;

  /// Creates an empty dataset of shape [0, row_dims...] that grows along its first dimension,
  /// chunked by `chunk_rows` rows and shuffle+deflate compressed (lossless: bits survive).
  void create_extendible(std::string_view name, ElementType type,
                         std::vector<std::uint64_t> row_dims, std::uint64_t chunk_rows,
                         const DatasetInfo& info) const;
  /// Appends whole rows (values.size() a multiple of the row size) to an extendible dataset.
  void append_rows(std::string_view name, std::span<const double> values) const;
  void append_rows(std::string_view name, std::span<const std::int64_t> values) const;
  /// Sets the number of rows; shrinking discards the rows past `rows`.
  void resize_rows(std::string_view name, std::uint64_t rows) const;
  /// Names of the filters in a dataset's pipeline, e.g. {"shuffle", "deflate"}.
  [[nodiscard]] std::vector<std::string> filters(std::string_view name) const;
  /// Removes a link (dataset or group) from this group; the space is not reclaimed.
  void remove(std::string_view name) const;
  /// The names of this group's members (datasets and groups), in name order.
  [[nodiscard]] std::vector<std::string> member_names() const;

  void attribute(std::string_view name, double value) const;
  void attribute(std::string_view name, std::int64_t value) const;
  void attribute(std::string_view name, std::span<const double> values) const;
  void attribute(std::string_view name, std::string_view value) const;
  /// 1-D attributes, e.g. H5MD's version = [1, 1] and box boundary = ["periodic", "none"].
  void attribute(std::string_view name, std::span<const std::int64_t> values) const;
  void attribute(std::string_view name, std::span<const std::string> values) const;
  [[nodiscard]] bool has_attribute(std::string_view name) const;
  /// The names of this group's attributes, in name order.
  [[nodiscard]] std::vector<std::string> attribute_names() const;
  [[nodiscard]] double read_double_attribute(std::string_view name) const;
  /// Exact for every int64 (read_double_attribute would round past 2^53).
  [[nodiscard]] std::int64_t read_int64_attribute(std::string_view name) const;
  [[nodiscard]] std::string read_string_attribute(std::string_view name) const;

  /// Every described field as an attribute named after its key.
  void attributes(const core::FieldList& fields) const;

  [[nodiscard]] const std::string& name() const noexcept { return name_; }
  /// The full path of a member, "/parameters/contact" for "contact" in /parameters.
  [[nodiscard]] std::string path_of(std::string_view object) const;

 private:
  /// IoError "FILE: WHAT 'GROUP/OBJECT': REASON"; `reason` (the system's, e.g. "No space left
  /// on device") is taken from HDF5's error stack when not given.
  [[noreturn]] void fail(std::string_view what, std::string_view object,
                         std::string reason = {}) const;
  /// ConfigError naming the file and the dataset unless it holds integers or floats.
  void require_numeric_dataset(std::string_view name) const;
  /// ConfigError: a dataset of an input file that HDF5 cannot read back.
  [[noreturn]] void refuse_unreadable(std::string_view name) const;
  /// A whole numeric dataset converted to T (HDF5 memory type mem_type), its claimed size
  /// checked against what the file stores first: read_doubles, read_int64s, read_bytes.
  template <class T>
  std::vector<T> read_numeric(std::string_view name, Handle::hid mem_type) const;
  Handle group_;
  std::string name_;
  std::filesystem::path file_;
};

/// Attributes every output file carries at its root: tool, version, git hash, command line,
/// schema name. `schema` is e.g. "dilatancy.phase_diagram/1"; readers accept later minor
/// versions and ignore datasets they do not know.
void write_provenance(const H5Group& root, std::string_view tool, std::string_view schema,
                      std::string_view command_line);

}  // namespace dilatancy::io

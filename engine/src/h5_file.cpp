#include "dilatancy/io/h5_file.hpp"

#include <hdf5.h>

#include <algorithm>
#include <array>
#include <fstream>
#include <numeric>

#include "dilatancy/core/build_info.hpp"
#include "dilatancy/core/error.hpp"

namespace dilatancy::io {

namespace {

/// HDF5 prints its own error stack to stderr by default; we report errors ourselves.
/// And no library shutdown at exit: a file whose close failed (a full disk) stays half-open
/// inside HDF5 1.10, and closing it again at exit crashed the process (SIGSEGV in
/// H5F__close_cb) after its one-line message. Every file is closed by its owner before exit.
void silence_hdf5_once() {
  static const bool done = [] {
    H5dont_atexit();  // must come before any other HDF5 call
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    return true;
  }();
  (void)done;
}

Handle owned(hid_t id, Handle::Closer close) { return Handle(id, close); }

/// The operating system's reason for the HDF5 failure just reported, e.g. "No space left on
/// device", from the error stack (the file driver records errno's text there), or "".
std::string system_reason() {
  std::string reason;
  const auto visit = [](unsigned, const H5E_error2_t* e, void* out) -> herr_t {
    constexpr std::string_view marker = "error message = '";
    const std::string_view text = e->desc != nullptr ? e->desc : "";
    const auto at = text.find(marker);
    if (at == std::string_view::npos) return 0;
    const auto from = at + marker.size();
    *static_cast<std::string*>(out) = std::string(text.substr(from, text.find('\'', from) - from));
    return 1;  // found: stop walking
  };
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_DOWNWARD, visit, &reason);
  return reason;
}

/// ": REASON" for a message, or `fallback` when HDF5 recorded no reason of the system's.
std::string with_reason(std::string_view fallback) {
  const std::string reason = system_reason();
  return reason.empty() ? std::string(fallback) : ": " + reason;
}

/// The size of the file holding `set` as HDF5 sees it, max(end of file, end of its allocated
/// space): on a file open for writing, space allocated but not yet flushed counts too. 0 when
/// it cannot be told.
std::uint64_t file_size_of(const Handle& set) {
  hsize_t file_bytes = 0;
  Handle file_id(H5Iget_file_id(set.get()), H5Fclose);
  if (!file_id.valid() || H5Fget_filesize(file_id.get(), &file_bytes) < 0) return 0;
  return file_bytes;
}

/// What `stored_count` found out about a dataset: its elements, and the bytes it stores in a
/// file of `file_bytes` bytes (not more than it).
struct StoredExtent {
  std::uint64_t count = 0, stored_bytes = 0, file_bytes = 0;
};

/// Before HDF5 reads a dataset of variable-length strings, the lengths it claims are checked
/// against the file: HDF5 allocates and clears a buffer of the longest claimed length before it
/// looks into the heap that holds the string, so one damaged length field made a 46 kB
/// collected table take 1.9 GB and 14 s (tests/fuzz, collected_table). Every string is stored
/// in the file, so together they are no longer than it. Only a contiguous dataset (what our
/// writer and h5py make) is checked; each of its elements is on disk a 4-byte little-endian
/// length and a heap id.
void check_string_lengths(const Handle& set, const StoredExtent& extent, const std::filesystem::path& file,
                          const std::string& where) {
  Handle props(H5Dget_create_plist(set.get()), H5Pclose);
  if (extent.count == 0 || !props.valid() || H5Pget_layout(props.get()) != H5D_CONTIGUOUS) return;
  const haddr_t offset = H5Dget_offset(set.get());
  const std::uint64_t stored = extent.stored_bytes;
  if (offset == HADDR_UNDEF || stored % extent.count != 0 || stored / extent.count < 4) return;
  hsize_t userblock = 0;
  Handle file_id(H5Iget_file_id(set.get()), H5Fclose);
  Handle file_props(file_id.valid() ? H5Fget_create_plist(file_id.get()) : H5I_INVALID_HID, H5Pclose);
  if (file_props.valid()) H5Pget_userblock(file_props.get(), &userblock);
  std::ifstream in(file, std::ios::binary);
  std::vector<unsigned char> raw(stored);
  in.seekg(static_cast<std::streamoff>(offset + userblock));
  if (!in.read(reinterpret_cast<char*>(raw.data()), static_cast<std::streamsize>(stored))) return;
  const std::uint64_t stride = stored / extent.count;
  std::uint64_t total = 0;
  for (std::uint64_t i = 0; i < extent.count; ++i) {
    const unsigned char* e = raw.data() + i * stride;
    total += std::uint64_t{e[0]} | std::uint64_t{e[1]} << 8 | std::uint64_t{e[2]} << 16 | std::uint64_t{e[3]} << 24;
  }
  if (total > extent.file_bytes)
    throw core::ConfigError(file.string() + ": dataset '" + where + "' claims strings of " + std::to_string(total) +
                            " bytes in all in a file of " + std::to_string(extent.file_bytes) +
                            " bytes (a damaged file?)");
}

/// A variable-length string type read from a file is refused unless its characters are bytes.
/// The character size is the type's base size, itself read from the file, and HDF5 allocates
/// and clears length × character size bytes per string before it reads the heap: one damaged
/// base size (4.3e9 bytes a character) made a 25 kB collected table take 78 s and 21 GB before
/// HDF5 refused it (tests/fuzz/regressions/collected_table/character_size_4GB.h5).
void require_byte_characters(Handle::hid type, const std::filesystem::path& file, const std::string& what) {
  Handle base(H5Tget_super(type), H5Tclose);
  const std::size_t size = base.valid() ? H5Tget_size(base.get()) : 0;
  if (size != 1)
    throw core::ConfigError(file.string() + ": " + what + " holds variable-length strings of " + std::to_string(size) +
                            "-byte characters: expected 1-byte characters (a damaged file?)");
}

/// The number of elements of dataset `name` of shape `shape`, once it is known that the file
/// stores them: a damaged file can claim any shape, and allocating for it hung or exhausted
/// memory (tests/fuzz: a 15 kB checkpoint claiming 2.7e9 doubles), or the product of the
/// dimensions could wrap. Deflate expands at most ~1032:1, so a filtered dataset may hold up
/// to 1100 times its stored bytes; an unfiltered one holds at most its stored bytes (every
/// dataset the tools write is written whole, so none has unallocated, fill-value parts).
/// The stored size is itself read from the file (a contiguous dataset's layout message, a
/// chunked one's chunk index), so it is trusted only up to the file's own size: no dataset
/// stores more bytes than the file holds (tests/fuzz/regressions/checkpoint/
/// storage_past_end_of_file.h5: a 15 kB checkpoint claiming 1.6 GB stored, whose read took
/// 7.5 s and 1.6 GB before HDF5 refused it, and past libFuzzer's limits under ASan).
/// A filtered dataset read as a wider type (uint8 as doubles) takes memory_element bytes per
/// element in memory; that is what the 1100:1 bound caps.
/// `set` is the caller's open dataset (the one it then reads), or invalid.
StoredExtent stored_count(const Handle& set, const std::vector<std::uint64_t>& shape,
                          std::uint64_t memory_element, const std::filesystem::path& file,
                          const std::string& where) {
  std::uint64_t count = 1;
  bool overflow = false;
  for (const std::uint64_t d : shape) overflow = overflow || __builtin_mul_overflow(count, d, &count);
  if (!set.valid() || overflow || count == 0) {
    if (overflow) throw core::ConfigError(file.string() + ": dataset '" + where + "' has an impossible shape (a damaged file?)");
    return {count};  // a dataset that cannot be opened is reported by the read itself
  }
  Handle type(H5Dget_type(set.get()), H5Tclose);
  const std::uint64_t element = type.valid() ? H5Tget_size(type.get()) : 0;
  Handle props(H5Dget_create_plist(set.get()), H5Pclose);
  const bool filtered = props.valid() && H5Pget_nfilters(props.get()) > 0;
  const std::uint64_t file_bytes = file_size_of(set);
  const std::uint64_t stored = H5Dget_storage_size(set.get());
  if (stored > file_bytes)
    throw core::ConfigError(file.string() + ": dataset '" + where + "' claims to store " + std::to_string(stored) +
                            " bytes in a file of " + std::to_string(file_bytes) + " bytes (a damaged file?)");
  std::uint64_t bytes = 0, memory = 0;
  if (element == 0 || __builtin_mul_overflow(count, element, &bytes) ||
      __builtin_mul_overflow(count, std::max(element, memory_element), &memory) ||
      (filtered ? memory > stored * 1100 : bytes > stored))
    throw core::ConfigError(file.string() + ": dataset '" + where + "' claims " + std::to_string(count) +
                            " elements but stores " + std::to_string(stored) + " bytes (a damaged file?)");
  return {count, stored, file_bytes};
}

/// A 1-D numeric attribute (replacing one of the same name); an empty list is a null
/// dataspace, which HDF5 allows where a zero-length simple one is refused.
template <class T>
bool array_attribute(hid_t object, const std::string& name, const T* data, std::size_t size,
                     hid_t file_type, hid_t memory_type) {
  const hsize_t count = size;
  Handle space(count == 0 ? H5Screate(H5S_NULL) : H5Screate_simple(1, &count, nullptr), H5Sclose);
  if (H5Aexists(object, name.c_str()) > 0) H5Adelete(object, name.c_str());
  Handle attr(H5Acreate2(object, name.c_str(), file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT),
              H5Aclose);
  return attr.valid() && (count == 0 || H5Awrite(attr.get(), memory_type, data) >= 0);
}

}  // namespace

Handle& Handle::operator=(Handle&& o) noexcept {
  if (this != &o) {
    if (valid() && close_ != nullptr) close_(id_);
    id_ = o.id_;
    close_ = o.close_;
    o.id_ = -1;
  }
  return *this;
}

Handle::~Handle() {
  if (valid() && close_ != nullptr) close_(id_);
}

bool Handle::close() noexcept {
  if (!valid()) return true;
  const bool closed = close_ == nullptr || close_(id_) >= 0;
  id_ = -1;
  return closed;
}

H5File H5File::create(const std::filesystem::path& path) {
  silence_hdf5_once();
  // The 1.8 file format (object header version 2): an attribute past the 64 KiB a compact
  // object header message holds, e.g. the /parameters text of a scene with 1000 explicit
  // grains, goes to dense storage instead of failing. Every HDF5 since 1.8 (2008) reads it.
  Handle access(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
  if (!access.valid() || H5Pset_libver_bounds(access.get(), H5F_LIBVER_V18, H5F_LIBVER_V18) < 0)
    throw core::IoError(path.string() + ": cannot set up the HDF5 file access");
  const hid_t id = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, access.get());
  if (id < 0) throw core::IoError(path.string() + ": cannot create HDF5 file" + with_reason(""));
  return H5File(path, owned(id, H5Fclose));
}

namespace {

/// ConfigError naming the path unless it is an existing HDF5 file.
void require_hdf5_file(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw core::ConfigError(path.string() + ": is a folder, expected an HDF5 file");
  if (!std::filesystem::is_regular_file(path, ec))
    throw core::ConfigError(path.string() + ": no such file");
  if (H5Fis_hdf5(path.c_str()) <= 0)
    throw core::ConfigError(path.string() + ": not an HDF5 file");
}

}  // namespace

H5File H5File::open_read(const std::filesystem::path& path) {
  silence_hdf5_once();
  require_hdf5_file(path);
  const hid_t id = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (id < 0) throw core::ConfigError(path.string() + ": cannot open HDF5 file (truncated?)");
  return H5File(path, owned(id, H5Fclose));
}

H5File H5File::open_read_write(const std::filesystem::path& path) {
  silence_hdf5_once();
  require_hdf5_file(path);
  const hid_t id = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  if (id < 0)
    throw core::ConfigError(path.string() + ": cannot open HDF5 file for writing (truncated?)");
  return H5File(path, owned(id, H5Fclose));
}

H5Group H5File::root() const {
  const hid_t g = H5Gopen2(file_.get(), "/", H5P_DEFAULT);
  if (g < 0) throw core::IoError(path_.string() + ": cannot open root group");
  return H5Group(owned(g, H5Gclose), "/", path_);
}

void H5File::close() {
  if (!file_.valid()) return;
  bool written = H5Fflush(file_.get(), H5F_SCOPE_GLOBAL) >= 0;
  std::string reason = written ? std::string() : with_reason(" (disk full?)");
  if (!file_.close() && written) {
    written = false;
    reason = with_reason(" (disk full?)");
  }
  if (!written) throw core::IoError(path_.string() + ": writing the HDF5 file failed" + reason);
}

void H5Group::fail(std::string_view what, std::string_view object, std::string reason) const {
  if (reason.empty()) reason = system_reason();
  throw core::IoError(file_.string() + ": " + std::string(what) + " '" + name_ +
                      (name_ == "/" ? "" : "/") + std::string(object) + "'" +
                      (reason.empty() ? "" : ": " + reason));
}

H5Group H5Group::create_group(std::string_view name) const {
  const std::string n(name);
  const hid_t g = H5Gcreate2(group_.get(), n.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (g < 0) fail("cannot create group", name);
  return H5Group(owned(g, H5Gclose), name_ == "/" ? "/" + n : name_ + "/" + n, file_);
}

H5Group H5Group::open_group(std::string_view name) const {
  const std::string n(name);
  if (!has(name)) throw core::ConfigError(file_.string() + ": missing group '" + path_of(n) + "'");
  const hid_t g = H5Gopen2(group_.get(), n.c_str(), H5P_DEFAULT);
  if (g < 0) fail("cannot open group", name);
  return H5Group(owned(g, H5Gclose), name_ == "/" ? "/" + n : name_ + "/" + n, file_);
}

bool H5Group::has(std::string_view name) const {
  const std::string n(name);
  return H5Lexists(group_.get(), n.c_str(), H5P_DEFAULT) > 0;
}

std::string H5Group::path_of(std::string_view object) const {
  if (object.empty()) return name_;
  return (name_ == "/" ? "/" : name_ + "/") + std::string(object);
}

namespace {

/// What an HDF5 type class holds, for messages ("strings: expected numbers").
std::string class_name(hid_t type) {
  switch (H5Tget_class(type)) {
    case H5T_INTEGER: return "integers";
    case H5T_FLOAT: return "floating-point numbers";
    case H5T_STRING: return "strings";
    case H5T_COMPOUND: return "compound records";
    case H5T_ENUM: return "enumerations";
    case H5T_VLEN: return "variable-length sequences";
    case H5T_ARRAY: return "arrays";
    case H5T_REFERENCE: return "references";
    default: return "values of an unusual type";
  }
}

bool is_numeric(hid_t type) {
  const H5T_class_t c = H5Tget_class(type);
  return c == H5T_INTEGER || c == H5T_FLOAT;
}

/// The widest number any writer stores: a 16-byte long double (HDF5's own types end at 8).
constexpr std::size_t kWidestNumber = 16;

/// A numeric type read from a file is refused when its numbers are wider than kWidestNumber.
/// The size is read from the file, and HDF5 allocates and clears a conversion buffer of at
/// least one element before it reads anything: a damaged size (1.6e9 bytes a double) made a
/// 15 kB checkpoint take 1.6 GB and 4.5 s, for a dataset of no elements at all
/// (tests/fuzz/regressions/checkpoint/number_size_1.6GB.h5).
void require_plausible_width(hid_t type, const std::filesystem::path& file, const std::string& what) {
  const std::size_t size = H5Tget_size(type);
  if (size == 0 || size > kWidestNumber)
    throw core::ConfigError(file.string() + ": " + what + " holds " + std::to_string(size) +
                            "-byte numbers: expected numbers of at most " + std::to_string(kWidestNumber) +
                            " bytes (a damaged file?)");
}

}  // namespace

void H5Group::require_numeric_dataset(std::string_view name) const {
  const std::string n(name);
  Handle set(H5Dopen2(group_.get(), n.c_str(), H5P_DEFAULT), H5Dclose);
  Handle type(set.valid() ? H5Dget_type(set.get()) : -1, H5Tclose);
  if (!type.valid())
    throw core::ConfigError(file_.string() + ": cannot open dataset '" + path_of(n) +
                            "' (damaged file?)");
  if (!is_numeric(type.get()))
    throw core::ConfigError(file_.string() + ": dataset '" + path_of(n) + "' holds " +
                            class_name(type.get()) + ": expected numbers");
  require_plausible_width(type.get(), file_, "dataset '" + path_of(n) + "'");
}

void H5Group::refuse_unreadable(std::string_view name) const {
  throw core::ConfigError(file_.string() + ": cannot read dataset '" + path_of(name) +
                          "' (damaged or truncated file?)");
}

namespace {

template <class T>
void write_dataset(hid_t group, const std::string& name, std::span<const T> values,
                   hid_t mem_type, hid_t file_type, std::vector<std::uint64_t> dims,
                   bool& ok, std::string& reason) {
  if (dims.empty()) dims = {values.size()};
  std::vector<hsize_t> shape(dims.begin(), dims.end());
  Handle space(H5Screate_simple(static_cast<int>(shape.size()), shape.data(), nullptr),
               H5Sclose);
  Handle props(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  // Compress anything large enough for it to matter; small datasets stay contiguous.
  if (values.size() >= 4096) {
    H5Pset_chunk(props.get(), static_cast<int>(shape.size()), shape.data());
    H5Pset_shuffle(props.get());
    H5Pset_deflate(props.get(), 4);
  }
  Handle set(H5Dcreate2(group, name.c_str(), file_type, space.get(), H5P_DEFAULT, props.get(),
                        H5P_DEFAULT),
             H5Dclose);
  ok = set.valid() &&
       H5Dwrite(set.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) >= 0 &&
       set.close();
  if (!ok) reason = system_reason();  // before another call clears HDF5's error stack
}

void string_attribute(hid_t object, const std::string& name, std::string_view value, bool& ok) {
  Handle type(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(type.get(), value.empty() ? 1 : value.size());
  H5Tset_strpad(type.get(), H5T_STR_NULLPAD);
  H5Tset_cset(type.get(), H5T_CSET_UTF8);
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  if (H5Aexists(object, name.c_str()) > 0) H5Adelete(object, name.c_str());
  Handle attr(H5Acreate2(object, name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT),
              H5Aclose);
  const std::string padded = value.empty() ? std::string(1, '\0') : std::string(value);
  ok = attr.valid() && H5Awrite(attr.get(), type.get(), padded.data()) >= 0;
}

template <class T>
void scalar_attribute(hid_t object, const std::string& name, T value, hid_t mem_type,
                      hid_t file_type, bool& ok) {
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  if (H5Aexists(object, name.c_str()) > 0) H5Adelete(object, name.c_str());
  Handle attr(H5Acreate2(object, name.c_str(), file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT),
              H5Aclose);
  ok = attr.valid() && H5Awrite(attr.get(), mem_type, &value) >= 0;
}

void describe_dataset(hid_t group, const std::string& name, const DatasetInfo& info, bool& ok) {
  Handle set(H5Dopen2(group, name.c_str(), H5P_DEFAULT), H5Dclose);
  bool a = false, b = false;
  string_attribute(set.get(), "unit", info.unit, a);
  string_attribute(set.get(), "description", info.description, b);
  ok = set.valid() && a && b;
}

}  // namespace

void H5Group::write(std::string_view name, std::span<const double> values,
                    const DatasetInfo& info, std::vector<std::uint64_t> dims) const {
  const std::string n(name);
  bool ok = false;
  std::string reason;
  write_dataset(group_.get(), n, values, H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE, std::move(dims), ok, reason);
  if (ok) describe_dataset(group_.get(), n, info, ok);
  if (!ok) fail("cannot write dataset", name, reason);
}

void H5Group::write(std::string_view name, std::span<const std::uint8_t> values,
                    const DatasetInfo& info, std::vector<std::uint64_t> dims) const {
  const std::string n(name);
  bool ok = false;
  std::string reason;
  write_dataset(group_.get(), n, values, H5T_NATIVE_UINT8, H5T_STD_U8LE, std::move(dims), ok, reason);
  if (ok) describe_dataset(group_.get(), n, info, ok);
  if (!ok) fail("cannot write dataset", name, reason);
}

std::vector<std::uint64_t> H5Group::dims(std::string_view name) const {
  const std::string n(name);
  if (!has(name)) throw core::ConfigError(file_.string() + ": missing dataset '" + path_of(n) + "'");
  Handle set(H5Dopen2(group_.get(), n.c_str(), H5P_DEFAULT), H5Dclose);
  if (!set.valid())
    throw core::ConfigError(file_.string() + ": '" + path_of(n) + "' is not a readable dataset");
  Handle space(H5Dget_space(set.get()), H5Sclose);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0) refuse_unreadable(name);
  std::vector<hsize_t> shape(static_cast<std::size_t>(rank));
  H5Sget_simple_extent_dims(space.get(), shape.data(), nullptr);
  return {shape.begin(), shape.end()};
}

template <class T>
std::vector<T> H5Group::read_numeric(std::string_view name, Handle::hid mem_type) const {
  const auto shape = dims(name);  // first: it names a missing dataset as missing
  require_numeric_dataset(name);
  const std::string n(name);
  Handle set(H5Dopen2(group_.get(), n.c_str(), H5P_DEFAULT), H5Dclose);
  std::vector<T> values(stored_count(set, shape, sizeof(T), file_, path_of(n)).count);
  if (set.valid() && values.empty()) return values;  // nothing to read: HDF5 is not asked
  if (!set.valid() || H5Dread(set.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) < 0)
    refuse_unreadable(name);
  return values;
}

std::vector<double> H5Group::read_doubles(std::string_view name) const {
  return read_numeric<double>(name, H5T_NATIVE_DOUBLE);
}
std::vector<std::int64_t> H5Group::read_int64s(std::string_view name) const {
  return read_numeric<std::int64_t>(name, H5T_NATIVE_INT64);
}
std::vector<std::uint8_t> H5Group::read_bytes(std::string_view name) const {
  return read_numeric<std::uint8_t>(name, H5T_NATIVE_UINT8);
}

void H5Group::attribute(std::string_view name, double value) const {
  bool ok = false;
  scalar_attribute(group_.get(), std::string(name), value, H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE, ok);
  if (!ok) fail("cannot write attribute", name);
}

void H5Group::attribute(std::string_view name, std::span<const double> values) const {
  if (!array_attribute(group_.get(), std::string(name), values.data(), values.size(),
                       H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE))
    fail("cannot write attribute", name);
}

void H5Group::attribute(std::string_view name, std::int64_t value) const {
  bool ok = false;
  scalar_attribute(group_.get(), std::string(name), value, H5T_NATIVE_INT64, H5T_STD_I64LE, ok);
  if (!ok) fail("cannot write attribute", name);
}

void H5Group::attribute(std::string_view name, std::string_view value) const {
  bool ok = false;
  string_attribute(group_.get(), std::string(name), value, ok);
  if (!ok) fail("cannot write attribute", name);
}

double H5Group::read_double_attribute(std::string_view name) const {
  const std::string n(name);
  if (!has_attribute(name))
    throw core::ConfigError(file_.string() + ": missing attribute '" + path_of(n) + "'");
  Handle attr(H5Aopen(group_.get(), n.c_str(), H5P_DEFAULT), H5Aclose);
  Handle type(attr.valid() ? H5Aget_type(attr.get()) : -1, H5Tclose);
  if (!type.valid())
    throw core::ConfigError(file_.string() + ": cannot open attribute '" + path_of(n) + "'");
  if (!is_numeric(type.get()))
    throw core::ConfigError(file_.string() + ": attribute '" + path_of(n) + "' holds " +
                            class_name(type.get()) + ": expected a number");
  require_plausible_width(type.get(), file_, "attribute '" + path_of(n) + "'");
  Handle space(H5Aget_space(attr.get()), H5Sclose);
  if (H5Sget_simple_extent_npoints(space.get()) != 1)
    throw core::ConfigError(file_.string() + ": attribute '" + path_of(n) +
                            "' holds several values: expected one number");
  double v = 0;
  if (H5Aread(attr.get(), H5T_NATIVE_DOUBLE, &v) < 0)
    throw core::ConfigError(file_.string() + ": cannot read attribute '" + path_of(n) + "'");
  return v;
}

std::string H5Group::read_string_attribute(std::string_view name) const {
  const std::string n(name);
  if (!has_attribute(name))
    throw core::ConfigError(file_.string() + ": missing attribute '" + path_of(n) + "'");
  Handle attr(H5Aopen(group_.get(), n.c_str(), H5P_DEFAULT), H5Aclose);
  Handle type(attr.valid() ? H5Aget_type(attr.get()) : -1, H5Tclose);
  if (!type.valid())
    throw core::ConfigError(file_.string() + ": cannot open attribute '" + path_of(n) + "'");
  if (H5Tget_class(type.get()) != H5T_STRING)
    throw core::ConfigError(file_.string() + ": attribute '" + path_of(n) + "' holds " +
                            class_name(type.get()) + ": expected a string");
  Handle space(H5Aget_space(attr.get()), H5Sclose);
  if (H5Sget_simple_extent_npoints(space.get()) != 1)
    throw core::ConfigError(file_.string() + ": attribute '" + path_of(n) +
                            "' holds several strings: expected one");
  if (H5Tis_variable_str(type.get()) > 0) {
    // Variable-length, as h5py and most other writers store a str attribute.
    require_byte_characters(type.get(), file_, "attribute '" + path_of(n) + "'");
    Handle memory(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(memory.get(), H5T_VARIABLE);
    H5Tset_cset(memory.get(), H5Tget_cset(type.get()));
    char* text = nullptr;
    if (H5Aread(attr.get(), memory.get(), &text) < 0)
      throw core::ConfigError(file_.string() + ": cannot read attribute '" + path_of(n) + "'");
    std::string value = text == nullptr ? std::string() : std::string(text);
    H5free_memory(text);
    return value;
  }
  std::string value(H5Tget_size(type.get()), '\0');
  if (H5Aread(attr.get(), type.get(), value.data()) < 0)
    throw core::ConfigError(file_.string() + ": cannot read attribute '" + path_of(n) + "'");
  value.resize(value.find_last_not_of('\0') + 1);
  return value;
}

void H5Group::attributes(const core::FieldList& fields) const {
  for (const auto& f : fields) {
    std::visit(
        [&](auto* target) {
          using T = std::remove_pointer_t<decltype(target)>;
          if constexpr (std::is_same_v<T, double>) attribute(f.key, *target);
          else if constexpr (std::is_same_v<T, std::optional<double>>) {
            if (*target) attribute(f.key, **target);  // an unset optional is simply absent
          } else if constexpr (std::is_same_v<T, std::vector<double>>) attribute(f.key, std::span<const double>(*target));
          else if constexpr (std::is_same_v<T, std::int64_t>) attribute(f.key, *target);
          else if constexpr (std::is_same_v<T, bool>) attribute(f.key, std::int64_t{*target});
          else attribute(f.key, std::string_view(*target));
        },
        f.target);
  }
}

void write_provenance(const H5Group& root, std::string_view tool, std::string_view schema,
                      std::string_view command_line) {
  root.attribute("tool", tool);
  root.attribute("schema", schema);
  root.attribute("dilatancy_version", core::build_info::version);
  root.attribute("git_hash", core::build_info::git_hash);
  root.attribute("command_line", command_line);
}

void H5Group::write(std::string_view name, std::span<const std::int64_t> values,
                    const DatasetInfo& info, std::vector<std::uint64_t> dims) const {
  const std::string n(name);
  bool ok = false;
  std::string reason;
  write_dataset(group_.get(), n, values, H5T_NATIVE_INT64, H5T_STD_I64LE, std::move(dims), ok, reason);
  if (ok) describe_dataset(group_.get(), n, info, ok);
  if (!ok) fail("cannot write dataset", name, reason);
}

namespace {

/// Extends an extendible dataset by values.size() / row elements and writes them at the end.
bool append_to(hid_t group, const std::string& name, const void* data, std::size_t count,
               hid_t mem_type, std::string& why, std::string& reason) {
  Handle set(H5Dopen2(group, name.c_str(), H5P_DEFAULT), H5Dclose);
  if (!set.valid()) return why = "cannot open dataset", false;
  Handle space(H5Dget_space(set.get()), H5Sclose);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 1) return why = "cannot read the shape of dataset", false;
  std::vector<hsize_t> shape(static_cast<std::size_t>(rank));
  H5Sget_simple_extent_dims(space.get(), shape.data(), nullptr);
  hsize_t row = 1;
  for (std::size_t i = 1; i < shape.size(); ++i) row *= shape[i];
  if (row == 0 || count % row != 0) return why = "row size does not divide the values of", false;
  if (count == 0) return true;
  std::vector<hsize_t> start(shape.size(), 0), extent = shape, block = shape;
  start[0] = shape[0];
  block[0] = count / row;
  extent[0] = shape[0] + block[0];
  if (H5Dset_extent(set.get(), extent.data()) < 0) return why = "cannot extend dataset", false;
  Handle file_space(H5Dget_space(set.get()), H5Sclose);
  Handle mem_space(H5Screate_simple(rank, block.data(), nullptr), H5Sclose);
  if (H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start.data(), nullptr, block.data(),
                          nullptr) < 0 ||
      H5Dwrite(set.get(), mem_type, mem_space.get(), file_space.get(), H5P_DEFAULT, data) < 0 ||
      !set.close())
    return why = "cannot append to dataset", reason = system_reason(), false;
  return true;
}

}  // namespace


void H5Group::create_extendible(std::string_view name, ElementType type,
                                std::vector<std::uint64_t> row_dims, std::uint64_t chunk_rows,
                                const DatasetInfo& info) const {
  const std::string n(name);
  std::vector<hsize_t> shape{0}, max_shape{H5S_UNLIMITED}, chunk{std::max<hsize_t>(chunk_rows, 1)};
  for (const auto d : row_dims) {
    shape.push_back(d);
    max_shape.push_back(d);
    chunk.push_back(std::max<hsize_t>(d, 1));
  }
  const int rank = static_cast<int>(shape.size());
  Handle space(H5Screate_simple(rank, shape.data(), max_shape.data()), H5Sclose);
  Handle props(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  // Shuffle groups the bytes of neighbouring samples, which deflate then compresses well.
  const bool props_ok = H5Pset_chunk(props.get(), rank, chunk.data()) >= 0 &&
                        H5Pset_shuffle(props.get()) >= 0 && H5Pset_deflate(props.get(), 4) >= 0;
  const hid_t file_type = type == ElementType::f64 ? H5T_IEEE_F64LE : H5T_STD_I64LE;
  Handle set(props_ok ? H5Dcreate2(group_.get(), n.c_str(), file_type, space.get(), H5P_DEFAULT,
                                   props.get(), H5P_DEFAULT)
                      : -1,
             H5Dclose);
  bool ok = set.valid();
  set = Handle();
  if (ok) describe_dataset(group_.get(), n, info, ok);
  if (!ok) fail("cannot create extendible dataset", name);
}

void H5Group::append_rows(std::string_view name, std::span<const double> values) const {
  std::string why, reason;
  if (!append_to(group_.get(), std::string(name), values.data(), values.size(),
                 H5T_NATIVE_DOUBLE, why, reason))
    fail(why, name, reason);
}

void H5Group::append_rows(std::string_view name, std::span<const std::int64_t> values) const {
  std::string why, reason;
  if (!append_to(group_.get(), std::string(name), values.data(), values.size(),
                 H5T_NATIVE_INT64, why, reason))
    fail(why, name, reason);
}

void H5Group::resize_rows(std::string_view name, std::uint64_t rows) const {
  const std::string n(name);
  Handle set(H5Dopen2(group_.get(), n.c_str(), H5P_DEFAULT), H5Dclose);
  if (!set.valid()) fail("cannot open dataset", name);
  Handle space(H5Dget_space(set.get()), H5Sclose);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 1) fail("cannot read the shape of dataset", name);
  std::vector<hsize_t> shape(static_cast<std::size_t>(rank));
  H5Sget_simple_extent_dims(space.get(), shape.data(), nullptr);
  shape[0] = rows;
  if (H5Dset_extent(set.get(), shape.data()) < 0 || !set.close()) fail("cannot resize dataset", name);
}

std::vector<std::string> H5Group::filters(std::string_view name) const {
  const std::string n(name);
  Handle set(H5Dopen2(group_.get(), n.c_str(), H5P_DEFAULT), H5Dclose);
  if (!set.valid()) fail("cannot open dataset", name);
  Handle props(H5Dget_create_plist(set.get()), H5Pclose);
  const int count = H5Pget_nfilters(props.get());
  std::vector<std::string> out;
  for (int i = 0; i < count; ++i) {
    unsigned flags = 0, config = 0;
    std::size_t n_values = 0;
    std::array<char, 64> filter_name{};
    if (H5Pget_filter2(props.get(), static_cast<unsigned>(i), &flags, &n_values, nullptr,
                       filter_name.size(), filter_name.data(), &config) < 0)
      fail("cannot read the filters of dataset", name);
    out.emplace_back(filter_name.data());
  }
  return out;
}

void H5Group::remove(std::string_view name) const {
  const std::string n(name);
  if (H5Ldelete(group_.get(), n.c_str(), H5P_DEFAULT) < 0) fail("cannot remove", name);
}

std::vector<std::string> H5Group::member_names() const {
  H5G_info_t info{};
  if (H5Gget_info(group_.get(), &info) < 0) fail("cannot list group", "");
  std::vector<std::string> out;
  for (hsize_t i = 0; i < info.nlinks; ++i) {
    // Index lookups instead of H5Literate: no C callback, so nothing can throw across one.
    const ssize_t size = H5Lget_name_by_idx(group_.get(), ".", H5_INDEX_NAME, H5_ITER_INC, i,
                                            nullptr, 0, H5P_DEFAULT);
    if (size < 0) fail("cannot list group", "");
    std::string member(static_cast<std::size_t>(size) + 1, '\0');
    H5Lget_name_by_idx(group_.get(), ".", H5_INDEX_NAME, H5_ITER_INC, i, member.data(),
                       member.size(), H5P_DEFAULT);
    member.resize(static_cast<std::size_t>(size));
    out.push_back(std::move(member));
  }
  return out;
}

void H5Group::attribute(std::string_view name, std::span<const std::int64_t> values) const {
  if (!array_attribute(group_.get(), std::string(name), values.data(), values.size(),
                       H5T_STD_I64LE, H5T_NATIVE_INT64))
    fail("cannot write attribute", name);
}

void H5Group::attribute(std::string_view name, std::span<const std::string> values) const {
  const std::string n(name);
  std::size_t width = 1;
  for (const auto& v : values) width = std::max(width, v.size());
  // One fixed-width, null-padded block: HDF5 stores an array of fixed strings contiguously.
  std::string block(width * values.size(), '\0');
  for (std::size_t i = 0; i < values.size(); ++i) values[i].copy(block.data() + i * width, width);
  Handle type(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(type.get(), width);
  H5Tset_strpad(type.get(), H5T_STR_NULLPAD);
  H5Tset_cset(type.get(), H5T_CSET_UTF8);
  const hsize_t count = values.size();
  Handle space(H5Screate_simple(1, &count, nullptr), H5Sclose);
  if (H5Aexists(group_.get(), n.c_str()) > 0) H5Adelete(group_.get(), n.c_str());
  Handle attr(H5Acreate2(group_.get(), n.c_str(), type.get(), space.get(), H5P_DEFAULT,
                         H5P_DEFAULT),
              H5Aclose);
  if (!attr.valid() || H5Awrite(attr.get(), type.get(), block.data()) < 0)
    fail("cannot write attribute", name);
}

bool H5Group::has_attribute(std::string_view name) const {
  const std::string n(name);
  return H5Aexists(group_.get(), n.c_str()) > 0;
}

std::vector<std::string> H5Group::attribute_names() const {
  H5O_info_t info{};
  if (H5Oget_info2(group_.get(), &info, H5O_INFO_NUM_ATTRS) < 0) fail("cannot list attributes", "");
  std::vector<std::string> out;
  for (hsize_t i = 0; i < info.num_attrs; ++i) {
    const ssize_t size = H5Aget_name_by_idx(group_.get(), ".", H5_INDEX_NAME, H5_ITER_INC, i,
                                            nullptr, 0, H5P_DEFAULT);
    if (size < 0) fail("cannot list attributes", "");
    std::string attr(static_cast<std::size_t>(size) + 1, '\0');
    H5Aget_name_by_idx(group_.get(), ".", H5_INDEX_NAME, H5_ITER_INC, i, attr.data(),
                       attr.size(), H5P_DEFAULT);
    attr.resize(static_cast<std::size_t>(size));
    out.push_back(std::move(attr));
  }
  return out;
}

std::int64_t H5Group::read_int64_attribute(std::string_view name) const {
  const std::string n(name);
  Handle attr(H5Aopen(group_.get(), n.c_str(), H5P_DEFAULT), H5Aclose);
  std::int64_t v = 0;
  if (!attr.valid())
    throw core::ConfigError(file_.string() + ": missing attribute '" + path_of(n) + "'");
  Handle type(H5Aget_type(attr.get()), H5Tclose);
  Handle space(H5Aget_space(attr.get()), H5Sclose);
  if (H5Tget_class(type.get()) != H5T_INTEGER || H5Sget_simple_extent_npoints(space.get()) != 1)
    throw core::ConfigError(file_.string() + ": attribute '" + path_of(n) + "' is not an integer");
  require_plausible_width(type.get(), file_, "attribute '" + path_of(n) + "'");
  if (H5Aread(attr.get(), H5T_NATIVE_INT64, &v) < 0)
    throw core::ConfigError(file_.string() + ": attribute '" + path_of(n) + "' is not an integer");
  return v;
}

void H5Group::write_strings(std::string_view name, std::span<const std::string> values,
                            const DatasetInfo& info) const {
  const std::string n(name);
  Handle type(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(type.get(), H5T_VARIABLE);
  H5Tset_cset(type.get(), H5T_CSET_UTF8);
  const hsize_t count = values.size();
  Handle space(H5Screate_simple(1, &count, nullptr), H5Sclose);
  Handle set(H5Dcreate2(group_.get(), n.c_str(), type.get(), space.get(), H5P_DEFAULT,
                        H5P_DEFAULT, H5P_DEFAULT),
             H5Dclose);
  std::vector<const char*> text;
  for (const auto& v : values) text.push_back(v.c_str());
  bool ok = set.valid() && (count == 0 || H5Dwrite(set.get(), type.get(), H5S_ALL, H5S_ALL,
                                                   H5P_DEFAULT, text.data()) >= 0) &&
            set.close();
  const std::string reason = ok ? std::string() : system_reason();
  if (ok) describe_dataset(group_.get(), n, info, ok);
  if (!ok) fail("cannot write dataset", name, reason);
}

std::vector<std::string> H5Group::read_strings(std::string_view name) const {
  const std::string n(name);
  const auto shape = dims(name);
  if (shape.size() != 1)
    throw core::ConfigError(file_.string() + ": dataset '" + path_of(n) + "' is not 1-D");
  Handle set(H5Dopen2(group_.get(), n.c_str(), H5P_DEFAULT), H5Dclose);
  Handle file_type(H5Dget_type(set.get()), H5Tclose);
  if (!set.valid() || H5Tget_class(file_type.get()) != H5T_STRING)
    throw core::ConfigError(file_.string() + ": dataset '" + path_of(n) + "' holds " +
                            class_name(file_type.get()) + ": expected strings");
  // Variable-length strings: a pointer each in memory.
  const StoredExtent extent = stored_count(set, shape, sizeof(char*), file_, path_of(n));
  const std::size_t count = extent.count;
  std::vector<std::string> out;
  out.reserve(count);
  if (count == 0) return out;
  if (H5Tis_variable_str(file_type.get()) > 0) {
    require_byte_characters(file_type.get(), file_, "dataset '" + path_of(n) + "'");
    check_string_lengths(set, extent, file_, path_of(n));
    Handle type(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(type.get(), H5T_VARIABLE);
    H5Tset_cset(type.get(), H5Tget_cset(file_type.get()));
    std::vector<char*> text(count, nullptr);
    if (H5Dread(set.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, text.data()) < 0)
      refuse_unreadable(name);
    for (const char* t : text) out.emplace_back(t == nullptr ? "" : t);
    // HDF5 allocated the strings; it must free them too.
    Handle space(H5Dget_space(set.get()), H5Sclose);
    H5Dvlen_reclaim(type.get(), space.get(), H5P_DEFAULT, text.data());
    return out;
  }
  const std::size_t width = H5Tget_size(file_type.get());
  std::string block(width * count, '\0');
  if (H5Dread(set.get(), file_type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, block.data()) < 0)
    refuse_unreadable(name);
  for (std::size_t i = 0; i < count; ++i) {
    std::string v = block.substr(i * width, width);
    v.resize(v.find_last_not_of('\0') + 1);
    out.push_back(std::move(v));
  }
  return out;
}

}  // namespace dilatancy::io

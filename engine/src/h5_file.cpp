#include "dilatancy/io/h5_file.hpp"

#include <hdf5.h>

#include <numeric>

#include "dilatancy/core/build_info.hpp"
#include "dilatancy/core/error.hpp"

namespace dilatancy::io {

namespace {

/// HDF5 prints its own error stack to stderr by default; we report errors ourselves.
void silence_hdf5_once() {
  static const bool done = [] {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    return true;
  }();
  (void)done;
}

Handle owned(hid_t id, Handle::Closer close) { return Handle(id, close); }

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

H5File H5File::create(const std::filesystem::path& path) {
  silence_hdf5_once();
  const hid_t id = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (id < 0) throw core::IoError(path.string() + ": cannot create HDF5 file");
  return H5File(path, owned(id, H5Fclose));
}

H5File H5File::open_read(const std::filesystem::path& path) {
  silence_hdf5_once();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw core::ConfigError(path.string() + ": no such file");
  if (H5Fis_hdf5(path.c_str()) <= 0)
    throw core::ConfigError(path.string() + ": not an HDF5 file");
  const hid_t id = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (id < 0) throw core::ConfigError(path.string() + ": cannot open HDF5 file (truncated?)");
  return H5File(path, owned(id, H5Fclose));
}

H5Group H5File::root() const {
  const hid_t g = H5Gopen2(file_.get(), "/", H5P_DEFAULT);
  if (g < 0) throw core::IoError(path_.string() + ": cannot open root group");
  return H5Group(owned(g, H5Gclose), "/", path_);
}

void H5File::close() {
  if (!file_.valid()) return;
  const bool flushed = H5Fflush(file_.get(), H5F_SCOPE_GLOBAL) >= 0;
  file_ = Handle();
  if (!flushed) throw core::IoError(path_.string() + ": writing the HDF5 file failed (disk full?)");
}

void H5Group::fail(std::string_view what, std::string_view object) const {
  throw core::IoError(file_.string() + ": " + std::string(what) + " '" + name_ +
                      (name_ == "/" ? "" : "/") + std::string(object) + "'");
}

H5Group H5Group::create_group(std::string_view name) const {
  const std::string n(name);
  const hid_t g = H5Gcreate2(group_.get(), n.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (g < 0) fail("cannot create group", name);
  return H5Group(owned(g, H5Gclose), name_ == "/" ? "/" + n : name_ + "/" + n, file_);
}

H5Group H5Group::open_group(std::string_view name) const {
  const std::string n(name);
  if (!has(name)) throw core::ConfigError(file_.string() + ": missing group '" + n + "'");
  const hid_t g = H5Gopen2(group_.get(), n.c_str(), H5P_DEFAULT);
  if (g < 0) fail("cannot open group", name);
  return H5Group(owned(g, H5Gclose), name_ == "/" ? "/" + n : name_ + "/" + n, file_);
}

bool H5Group::has(std::string_view name) const {
  const std::string n(name);
  return H5Lexists(group_.get(), n.c_str(), H5P_DEFAULT) > 0;
}

namespace {

template <class T>
void write_dataset(hid_t group, const std::string& name, std::span<const T> values,
                   hid_t mem_type, hid_t file_type, std::vector<std::uint64_t> dims,
                   bool& ok) {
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
       H5Dwrite(set.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) >= 0;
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
  write_dataset(group_.get(), n, values, H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE, std::move(dims), ok);
  if (ok) describe_dataset(group_.get(), n, info, ok);
  if (!ok) fail("cannot write dataset (disk full?)", name);
}

void H5Group::write(std::string_view name, std::span<const std::uint8_t> values,
                    const DatasetInfo& info, std::vector<std::uint64_t> dims) const {
  const std::string n(name);
  bool ok = false;
  write_dataset(group_.get(), n, values, H5T_NATIVE_UINT8, H5T_STD_U8LE, std::move(dims), ok);
  if (ok) describe_dataset(group_.get(), n, info, ok);
  if (!ok) fail("cannot write dataset (disk full?)", name);
}

std::vector<std::uint64_t> H5Group::dims(std::string_view name) const {
  const std::string n(name);
  if (!has(name)) throw core::ConfigError(file_.string() + ": missing dataset '" + n + "'");
  Handle set(H5Dopen2(group_.get(), n.c_str(), H5P_DEFAULT), H5Dclose);
  if (!set.valid()) fail("cannot open dataset", name);
  Handle space(H5Dget_space(set.get()), H5Sclose);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0) fail("cannot read the shape of dataset", name);
  std::vector<hsize_t> shape(static_cast<std::size_t>(rank));
  H5Sget_simple_extent_dims(space.get(), shape.data(), nullptr);
  return {shape.begin(), shape.end()};
}

std::vector<double> H5Group::read_doubles(std::string_view name) const {
  const auto shape = dims(name);
  const auto count = std::accumulate(shape.begin(), shape.end(), std::uint64_t{1},
                                     std::multiplies<>());
  std::vector<double> values(count);
  const std::string n(name);
  Handle set(H5Dopen2(group_.get(), n.c_str(), H5P_DEFAULT), H5Dclose);
  if (!set.valid() ||
      H5Dread(set.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) < 0)
    fail("cannot read dataset", name);
  return values;
}

void H5Group::attribute(std::string_view name, double value) const {
  bool ok = false;
  scalar_attribute(group_.get(), std::string(name), value, H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE, ok);
  if (!ok) fail("cannot write attribute", name);
}

void H5Group::attribute(std::string_view name, std::span<const double> values) const {
  const std::string n(name);
  const hsize_t count = values.size();
  Handle space(count == 0 ? H5Screate(H5S_NULL) : H5Screate_simple(1, &count, nullptr), H5Sclose);
  if (H5Aexists(group_.get(), n.c_str()) > 0) H5Adelete(group_.get(), n.c_str());
  Handle attr(H5Acreate2(group_.get(), n.c_str(), H5T_IEEE_F64LE, space.get(), H5P_DEFAULT,
                         H5P_DEFAULT),
              H5Aclose);
  if (!attr.valid() || (count > 0 && H5Awrite(attr.get(), H5T_NATIVE_DOUBLE, values.data()) < 0))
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
  Handle attr(H5Aopen(group_.get(), n.c_str(), H5P_DEFAULT), H5Aclose);
  double v = 0;
  if (!attr.valid() || H5Aread(attr.get(), H5T_NATIVE_DOUBLE, &v) < 0)
    throw core::ConfigError(file_.string() + ": missing or non-numeric attribute '" + n + "'");
  return v;
}

std::string H5Group::read_string_attribute(std::string_view name) const {
  const std::string n(name);
  Handle attr(H5Aopen(group_.get(), n.c_str(), H5P_DEFAULT), H5Aclose);
  if (!attr.valid())
    throw core::ConfigError(file_.string() + ": missing attribute '" + n + "'");
  Handle type(H5Aget_type(attr.get()), H5Tclose);
  if (H5Tget_class(type.get()) != H5T_STRING || H5Tis_variable_str(type.get()) > 0)
    throw core::ConfigError(file_.string() + ": attribute '" + n + "' is not a fixed string");
  std::string value(H5Tget_size(type.get()), '\0');
  if (H5Aread(attr.get(), type.get(), value.data()) < 0)
    throw core::ConfigError(file_.string() + ": cannot read attribute '" + n + "'");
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

}  // namespace dilatancy::io

// h5_edit: damages an HDF5 file in one precise way, for the malformed-input corpus
// (tests/corpus). h5py is not used by the corpus, and HDF5's command-line tools are not
// guaranteed on a fresh machine, so the corpus makes its bad files with this helper.
//   h5_edit FILE attr-str    OBJECT NAME VALUE   fixed-length string attribute (replaced)
//   h5_edit FILE attr-vlen   OBJECT NAME VALUE   variable-length string attribute (h5py's kind)
//   h5_edit FILE attr-int    OBJECT NAME VALUE   int64 scalar attribute
//   h5_edit FILE attr-double OBJECT NAME VALUE   double scalar attribute (nan, inf allowed)
//   h5_edit FILE attr-delete OBJECT NAME
//   h5_edit FILE delete      PATH                unlinks a dataset or group
//   h5_edit FILE group       PATH                creates an empty group
//   h5_edit FILE length      PATH                prints the number of elements of a dataset
//   h5_edit FILE set-double  PATH INDEX VALUE    one element of a double dataset (flat index)
//   h5_edit FILE doubles     PATH V1,V2,...      replaces PATH by a 1-D double dataset
//   h5_edit FILE strings     PATH A,B,...        replaces PATH by a 1-D variable-length string dataset
// Exit 0 on success, 1 with a message on any failure.
#include <hdf5.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace {

[[noreturn]] void die(const std::string& what) {
  std::fprintf(stderr, "h5_edit: %s\n", what.c_str());
  std::exit(1);
}

std::vector<std::string> split(const std::string& text) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = text.find(',', start);
    out.push_back(text.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

void replace_attribute(hid_t object, const char* name, hid_t type, const void* data) {
  if (H5Aexists(object, name) > 0 && H5Adelete(object, name) < 0) die(std::string("cannot delete attribute ") + name);
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t attr = H5Acreate2(object, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
  if (attr < 0 || H5Awrite(attr, type, data) < 0) die(std::string("cannot write attribute ") + name);
  H5Aclose(attr);
  H5Sclose(space);
}

void unlink_if_there(hid_t file, const std::string& path) {
  if (H5Lexists(file, path.c_str(), H5P_DEFAULT) > 0 && H5Ldelete(file, path.c_str(), H5P_DEFAULT) < 0)
    die("cannot delete " + path);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 4) die("usage: h5_edit FILE OPERATION ARGS... (see the source)");
  const std::string op = argv[2];
  const hid_t file = H5Fopen(argv[1], op == "length" ? H5F_ACC_RDONLY : H5F_ACC_RDWR, H5P_DEFAULT);
  if (file < 0) die(std::string("cannot open ") + argv[1]);
  auto need = [&](int n) {
    if (argc != 3 + n) die(op + ": expected " + std::to_string(n) + " arguments");
  };
  if (op.rfind("attr-", 0) == 0) {
    need(op == "attr-delete" ? 2 : 3);
    const hid_t object = H5Oopen(file, argv[3], H5P_DEFAULT);
    if (object < 0) die(std::string("no object ") + argv[3]);
    const char* name = argv[4];
    if (op == "attr-delete") {
      if (H5Adelete(object, name) < 0) die(std::string("no attribute ") + name);
    } else if (op == "attr-str") {
      const std::string value = argv[5];
      const hid_t type = H5Tcopy(H5T_C_S1);
      H5Tset_size(type, value.empty() ? 1 : value.size());
      H5Tset_strpad(type, H5T_STR_NULLPAD);
      std::string padded = value.empty() ? std::string(1, '\0') : value;
      replace_attribute(object, name, type, padded.data());
      H5Tclose(type);
    } else if (op == "attr-vlen") {
      const hid_t type = H5Tcopy(H5T_C_S1);
      H5Tset_size(type, H5T_VARIABLE);
      H5Tset_cset(type, H5T_CSET_UTF8);
      const char* value = argv[5];
      replace_attribute(object, name, type, &value);
      H5Tclose(type);
    } else if (op == "attr-int") {
      const long long value = std::strtoll(argv[5], nullptr, 10);
      const std::int64_t v = value;
      replace_attribute(object, name, H5T_NATIVE_INT64, &v);
    } else if (op == "attr-double") {
      const double value = std::strtod(argv[5], nullptr);
      replace_attribute(object, name, H5T_NATIVE_DOUBLE, &value);
    } else {
      die("unknown operation " + op);
    }
    H5Oclose(object);
  } else if (op == "delete") {
    need(1);
    if (H5Ldelete(file, argv[3], H5P_DEFAULT) < 0) die(std::string("cannot delete ") + argv[3]);
  } else if (op == "length") {
    need(1);
    const hid_t set = H5Dopen2(file, argv[3], H5P_DEFAULT);
    if (set < 0) die(std::string("no dataset ") + argv[3]);
    const hid_t space = H5Dget_space(set);
    std::printf("%lld\n", static_cast<long long>(H5Sget_simple_extent_npoints(space)));
    H5Sclose(space);
    H5Dclose(set);
  } else if (op == "group") {
    need(1);
    const hid_t group = H5Gcreate2(file, argv[3], H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    if (group < 0) die(std::string("cannot create group ") + argv[3]);
    H5Gclose(group);
  } else if (op == "set-double") {
    need(3);
    const hid_t set = H5Dopen2(file, argv[3], H5P_DEFAULT);
    if (set < 0) die(std::string("no dataset ") + argv[3]);
    const hid_t space = H5Dget_space(set);
    const hssize_t count = H5Sget_simple_extent_npoints(space);
    const long long index = std::strtoll(argv[4], nullptr, 10);
    if (index < 0 || index >= count) die("index out of range");
    std::vector<double> values(static_cast<std::size_t>(count));
    if (H5Dread(set, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) < 0) die("cannot read");
    values[static_cast<std::size_t>(index)] = std::strtod(argv[5], nullptr);
    if (H5Dwrite(set, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) < 0) die("cannot write");
    H5Sclose(space);
    H5Dclose(set);
  } else if (op == "doubles" || op == "strings") {
    need(2);
    const std::string path = argv[3];
    const std::vector<std::string> items = argv[4][0] == '\0' ? std::vector<std::string>{} : split(argv[4]);
    unlink_if_there(file, path);
    const hsize_t count = items.size();
    const hid_t space = H5Screate_simple(1, &count, nullptr);
    hid_t set = -1;
    if (op == "doubles") {
      std::vector<double> values;
      for (const auto& item : items) values.push_back(std::strtod(item.c_str(), nullptr));
      set = H5Dcreate2(file, path.c_str(), H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
      if (set < 0 || (count > 0 && H5Dwrite(set, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) < 0))
        die("cannot write " + path);
    } else {
      const hid_t type = H5Tcopy(H5T_C_S1);
      H5Tset_size(type, H5T_VARIABLE);
      std::vector<const char*> text;
      for (const auto& item : items) text.push_back(item.c_str());
      set = H5Dcreate2(file, path.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
      if (set < 0 || (count > 0 && H5Dwrite(set, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, text.data()) < 0))
        die("cannot write " + path);
      H5Tclose(type);
    }
    H5Dclose(set);
    H5Sclose(space);
  } else {
    die("unknown operation " + op);
  }
  if (H5Fclose(file) < 0) die("cannot close the file");
  return 0;
}

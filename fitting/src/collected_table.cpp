#include "dilatancy/fit/collected_table.hpp"

#include <fstream>
#include <tuple>
#include <variant>

#include "dilatancy/core/error.hpp"
#include "dilatancy/core/json_writer.hpp"
#include "dilatancy/core/parameter.hpp"
#include "dilatancy/io/atomic_output.hpp"
#include "dilatancy/io/h5_file.hpp"

namespace dilatancy::fit {

namespace {

/// One column of a table of `Row`s: its name (dataset, CSV header), unit, meaning and the
/// member it holds. Every column is listed once, here, for the writer, the reader and the CSV.
template <class Row>
struct Column {
  std::string_view name, unit, description;
  std::variant<double Row::*, std::int64_t Row::*, bool Row::*, std::string Row::*> member;
};

using P = CollectedPoint;
const Column<P> kPointColumns[] = {
    {"U", "sigma1/time", "shear.U, the piston's x velocity", &P::U},
    {"gamma", "1/time", "contact damping gamma' (resolved from e or zeta when given so)", &P::gamma},
    {"law", "", "contact.law: hooke or hertz", &P::law},
    {"seed", "1", "run.seed", &P::seed},
    {"mean_delta", "sigma1", "<delta> over the steady part", &P::mean_delta},
    {"mean_delta_error", "sigma1", "standard error of <delta> (block averaging)", &P::mean_delta_error},
    {"n_effective", "1", "effective independent samples behind <delta>", &P::n_effective},
    {"f_mean", "1/time", "<f> = int f S df / int S df over (0, f_max]", &P::f_mean},
    {"f_mean_error", "1/time", "|<f>(f_max) - <f>(f_max/2)|: a systematic bound", &P::f_mean_error},
    {"F", "1", "F = <f>/gamma (paper Eq. 5)", &P::F},
    {"x", "1", "x = sqrt(g/sigma)/gamma", &P::x},
    {"phi", "1", "mean area fraction of the dilated layer (NaN: no profiles or no layer)", &P::phi},
    {"rest_height", "sigma1", "L_y(0), the piston height at rest after the preparation",
     &P::rest_height},
    {"sigma", "sigma1", "sigma of the theory: grains.sigma1", &P::sigma},
    {"g", "g", "gravity.g", &P::g},
    {"P", "m*g/sigma1", "piston.P, the load pressure", &P::P},
    {"file", "", "the run file, relative to the sweep directory", &P::file},
    {"P0", "m*g/sigma1", "prepare.P0, the pressure that ends the compression", &P::P0},
    {"N", "1", "grains.N", &P::N},
    {"Lx", "sigma1", "box.Lx", &P::Lx},
    {"f_peak", "1/time", "frequency of the largest S(f), f > 0", &P::f_peak},
    {"f_max", "1/time", "upper end of <f>'s integral", &P::f_max},
    {"layer_thickness", "sigma1", "dilated-layer thickness h (NaN: no profiles)", &P::layer_thickness},
    {"transient_end", "time", "time of the first steady sample", &P::transient_end},
    {"steady_duration", "time", "length of the steady part", &P::steady_duration},
    {"warning_count", "1", "warnings of the reduction (listed in the run's /reduction)",
     &P::warning_count},
    {"reduction_options", "", "options of the run's /reduction, key=value ...", &P::reduction_options},
};

using E = UcEstimate;
const Column<E> kUcColumns[] = {
    {"law", "", "contact.law of the group", &E::law},
    {"gamma", "1/time", "gamma' of the group", &E::gamma},
    {"U_c", "sigma1/time", "U where <delta>(U) = threshold (NaN: no estimate)", &E::U_c},
    {"U_c_error", "sigma1/time", "its error, propagated from the two points' error bars", &E::U_c_error},
    {"method", "", "how U_c was obtained", &E::method},
    {"bracketed", "1", "1: the threshold lies between the two points; 0: extrapolated", &E::bracketed},
    {"estimated", "1", "1: U_c estimated; 0: no estimate (see warning)", &E::estimated},
    {"threshold", "sigma1", "the <delta> level of U_c (sigma1 of the runs)", &E::threshold},
    {"U_below", "sigma1/time", "lower U of the two points used", &E::U_below},
    {"U_above", "sigma1/time", "upper U of the two points used", &E::U_above},
    {"delta_below", "sigma1", "<delta> at U_below (mean over seeds)", &E::delta_below},
    {"delta_above", "sigma1", "<delta> at U_above (mean over seeds)", &E::delta_above},
    {"delta_below_error", "sigma1", "error of delta_below", &E::delta_below_error},
    {"delta_above_error", "sigma1", "error of delta_above", &E::delta_above_error},
    {"points", "1", "distinct U values of the group", &E::points},
    {"warning", "", "why the estimate is doubtful or absent (empty: none)", &E::warning},
};

template <class Row, std::size_t Count>
void write_columns(const io::H5Group& group, const std::vector<Row>& rows,
                   const Column<Row> (&columns)[Count]) {
  for (const auto& c : columns) {
    const io::DatasetInfo info{c.unit, c.description};
    std::visit(
        [&](auto member) {
          using T = std::remove_cvref_t<decltype(std::declval<Row>().*member)>;
          if constexpr (std::is_same_v<T, double>) {
            std::vector<double> v;
            for (const auto& r : rows) v.push_back(r.*member);
            group.write(c.name, std::span<const double>(v), info);
          } else if constexpr (std::is_same_v<T, std::string>) {
            std::vector<std::string> v;
            for (const auto& r : rows) v.push_back(r.*member);
            group.write_strings(c.name, v, info);
          } else {  // int64 and bool, both stored as int64
            std::vector<std::int64_t> v;
            for (const auto& r : rows) v.push_back(static_cast<std::int64_t>(r.*member));
            group.write(c.name, std::span<const std::int64_t>(v), info);
          }
        },
        c.member);
  }
}

template <class Row, std::size_t Count>
std::vector<Row> read_columns(const io::H5Group& group, const std::filesystem::path& file,
                              const Column<Row> (&columns)[Count]) {
  auto where = [&](std::string_view column) {
    return file.string() + ": " + group.name() + "/" + std::string(column);
  };
  std::size_t rows = 0;
  for (std::size_t i = 0; i < Count; ++i) {
    const Column<Row>& c = columns[i];
    if (!group.has(c.name))
      throw core::ConfigError(where(c.name) + " is missing: not a complete " +
                              std::string(kCollectedSchema) + " table");
    const auto shape = group.dims(c.name);
    if (shape.size() != 1)
      throw core::ConfigError(where(c.name) + " is not a 1-D column");
    if (i == 0) rows = shape[0];
    else if (shape[0] != rows)
      throw core::ConfigError(where(c.name) + " has " + std::to_string(shape[0]) +
                              " rows; the other columns have " + std::to_string(rows));
  }
  std::vector<Row> out(rows);
  for (const auto& c : columns) {
    std::visit(
        [&](auto member) {
          using T = std::remove_cvref_t<decltype(std::declval<Row>().*member)>;
          if constexpr (std::is_same_v<T, double>) {
            const auto v = group.read_doubles(c.name);
            for (std::size_t r = 0; r < rows; ++r) out[r].*member = v[r];
          } else if constexpr (std::is_same_v<T, std::string>) {
            const auto v = group.read_strings(c.name);
            for (std::size_t r = 0; r < rows; ++r) out[r].*member = v[r];
          } else {
            const auto v = group.read_int64s(c.name);
            for (std::size_t r = 0; r < rows; ++r) out[r].*member = static_cast<T>(v[r]);
          }
        },
        c.member);
  }
  return out;
}

/// RFC 4180: a field holding a comma, a quote or a line break is quoted, quotes doubled.
std::string csv_field(std::string_view text) {
  if (text.find_first_of(",\"\r\n") == std::string_view::npos) return std::string(text);
  std::string out = "\"";
  for (const char ch : text) {
    if (ch == '"') out.push_back('"');
    out.push_back(ch);
  }
  out.push_back('"');
  return out;
}

void write_csv(const std::vector<CollectedPoint>& points, const std::filesystem::path& path) {
  io::AtomicOutput out(path);
  {
    std::ofstream csv(out.temporary(), std::ios::binary);
    if (!csv) throw core::IoError(out.temporary().string() + ": cannot create the CSV file");
    bool first = true;
    for (const auto& c : kPointColumns) {
      csv << (first ? "" : ",") << c.name;
      first = false;
    }
    csv << "\n";
    for (const auto& p : points) {
      first = true;
      for (const auto& c : kPointColumns) {
        if (!first) csv << ",";
        first = false;
        std::visit(
            [&](auto member) {
              using T = std::remove_cvref_t<decltype(p.*member)>;
              if constexpr (std::is_same_v<T, double>) csv << core::format_double(p.*member);
              else if constexpr (std::is_same_v<T, std::string>) csv << csv_field(p.*member);
              else csv << static_cast<std::int64_t>(p.*member);
            },
            c.member);
      }
      csv << "\n";
    }
    csv.close();
    if (!csv)
      throw core::IoError(out.temporary().string() + ": writing the CSV file failed (disk full?)");
  }
  out.commit();
}

template <class Row, std::size_t Count>
void json_fields(core::JsonWriter& json, const Row& row, const Column<Row> (&columns)[Count]) {
  for (const auto& c : columns)
    std::visit(
        [&](auto member) {
          using T = std::remove_cvref_t<decltype(row.*member)>;
          if constexpr (std::is_same_v<T, std::string>)
            json.field(c.name, std::string_view(row.*member));
          else
            json.field(c.name, row.*member);
        },
        c.member);
}

}  // namespace

void write_json_fields(core::JsonWriter& json, const CollectedPoint& point) {
  json_fields(json, point, kPointColumns);
}

void write_json_fields(core::JsonWriter& json, const UcEstimate& estimate) {
  json_fields(json, estimate, kUcColumns);
}

std::vector<std::string_view> collected_column_names() {
  std::vector<std::string_view> names;
  for (const auto& c : kPointColumns) names.push_back(c.name);
  return names;
}

void write_collected_table(const CollectedTable& table, const std::filesystem::path& h5_path,
                           const std::filesystem::path& csv_path) {
  {
    io::AtomicOutput out(h5_path);
    io::H5File file = io::H5File::create(out.temporary());
    const io::H5Group root = file.root();
    io::write_provenance(root, "dilatancy-fit collect", kCollectedSchema, table.created_by);
    root.attribute("tool_version", table.tool_version);
    root.attribute("created_by", table.created_by);
    root.attribute("sweep_dir", table.sweep_dir);
    root.attribute("rows", static_cast<std::int64_t>(table.points.size()));
    write_columns(root.create_group("points"), table.points, kPointColumns);
    write_columns(root.create_group("uc"), table.uc, kUcColumns);
    file.close();
    out.commit();
  }
  if (!csv_path.empty()) write_csv(table.points, csv_path);
}

CollectedTable read_collected_table(const std::filesystem::path& h5_path) {
  const io::H5File file = io::H5File::open_read(h5_path);
  const io::H5Group root = file.root();
  const std::string schema =
      root.has_attribute("schema") ? root.read_string_attribute("schema") : std::string();
  if (schema != kCollectedSchema)
    throw core::ConfigError(h5_path.string() + ": not a collected table (schema '" + schema +
                            "', expected '" + std::string(kCollectedSchema) +
                            "'; made by dilatancy-fit collect)");
  for (const std::string_view group : {"points", "uc"})
    if (!root.has(group))
      throw core::ConfigError(h5_path.string() + ": /" + std::string(group) +
                              " is missing: not a complete " + std::string(kCollectedSchema) +
                              " table");
  CollectedTable t;
  t.points = read_columns(root.open_group("points"), h5_path, kPointColumns);
  // The columns every fit computes with: a row that collect could not have written (NaN,
  // a negative speed) is refused here, naming the row, rather than deep inside a fit.
  // (f_mean, F, x, phi, ... may be NaN: they are documented as such.)
  using P = CollectedPoint;
  const std::tuple<const char*, double P::*, core::Bound> checked[] = {
      {"U", &P::U, core::bounds::non_negative},
      {"gamma", &P::gamma, core::bounds::non_negative},
      {"mean_delta", &P::mean_delta, core::bounds::finite},
      {"mean_delta_error", &P::mean_delta_error, core::bounds::non_negative},
      {"sigma", &P::sigma, core::bounds::positive},
      {"g", &P::g, core::bounds::non_negative}};
  for (std::size_t row = 0; row < t.points.size(); ++row)
    for (const auto& [name, member, bound] : checked)
      if (!bound.admits(t.points[row].*member))
        throw core::ConfigError(h5_path.string() + ": /points/" + name + " at row " + std::to_string(row) +
                                " = " + core::format_double(t.points[row].*member) + ": expected " +
                                std::string(bound.allowed) + " (damaged table? collect it again)");
  t.uc = read_columns(root.open_group("uc"), h5_path, kUcColumns);
  t.tool_version = root.read_string_attribute("tool_version");
  t.created_by = root.read_string_attribute("created_by");
  t.sweep_dir = root.read_string_attribute("sweep_dir");
  return t;
}

}  // namespace dilatancy::fit

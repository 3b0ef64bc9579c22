// cdprkit::Bundle: a bundle folder read in C++ (cdprkit/cdprkit.hpp), with the checks and the
// messages of Python's cdprkit/bundle (read_manifest, verify_files, load_bundle), step for step.
//
// JSON comes through nlohmann/json, a private build dependency (found from CMake through the
// nlohmann_json Python package; see CMakeLists.txt); nothing of it reaches the public header.
#include "cdprkit/cdprkit.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <utility>
#include <vector>

#include "cdprkit/fk_model.hpp"
#include "cdprkit/network.hpp"
#include "cdprkit/pose_solver.hpp"
#include "cdprkit/sha256.hpp"
#include "cdprkit/solver.hpp"

#ifndef CDPRKIT_VERSION
#define CDPRKIT_VERSION "0+unknown"
#endif

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace cdprkit {

namespace {

// What Python's cdprkit/bundle reads: keep these in step with FORMAT_VERSION, MANIFEST_KEYS, ...
constexpr int format_version = 2;
const char* const manifest_name = "manifest.json";
const char* const core_name = "core.json";
const char* const self_hash = "manifest_sha256";
const char* const required_files[] = {"geometry.yaml", "core.json", "reference_points.json", "network.safetensors",
                                      "lm/lm_solve.casadi"};
const char* const manifest_keys[] = {"format_version", "cdprkit_version", "geometry", "pipeline", "stages",
                                     "bounds", "errors", "files", self_hash};

// ---- paths as pathlib prints them ------------------------------------------------------------------

// str(Path(text)): no empty or "." components, no trailing slash ("." for nothing).
std::string pure_path(const std::string& text) {
    std::vector<std::string> parts;
    std::string part;
    std::istringstream in(text);
    while (std::getline(in, part, '/'))
        if (!part.empty() && part != ".") parts.push_back(part);
    std::string out = !text.empty() && text[0] == '/' ? "/" : "";
    for (std::size_t i = 0; i < parts.size(); ++i) out += (i ? "/" : "") + parts[i];
    return out.empty() ? "." : out;
}

// str(Path(folder) / name)
std::string join(const std::string& folder, const std::string& name) {
    if (folder == ".") return pure_path(name);
    return pure_path(folder + "/" + name);
}

Error fail(const std::string& path, const std::string& message) { return Error(path + ": " + message); }

// ---- JSON as Python's json.dumps writes it -------------------------------------------------------

// repr(float): the shortest digits that read back to x, positional for 1e-4 <= |x| < 1e16.
std::string float_repr(double x) {
    if (std::isnan(x)) return "NaN";
    if (std::isinf(x)) return x > 0 ? "Infinity" : "-Infinity";
    char buf[64];
    const auto res = std::to_chars(buf, buf + sizeof buf, std::fabs(x), std::chars_format::scientific);
    const std::string sci(buf, res.ptr);  // d[.ddd]e(+|-)XX
    const std::size_t e = sci.find('e');
    std::string digits = sci.substr(0, e);
    digits.erase(std::remove(digits.begin(), digits.end(), '.'), digits.end());
    const int exponent = std::stoi(sci.substr(e + 1));
    std::string out = std::signbit(x) ? "-" : "";
    if (exponent < -4 || exponent >= 16) {
        out += digits.substr(0, 1);
        if (digits.size() > 1) out += "." + digits.substr(1);
        char ex[16];
        std::snprintf(ex, sizeof ex, "e%c%02d", exponent < 0 ? '-' : '+', std::abs(exponent));
        return out + ex;
    }
    if (exponent < 0) return out + "0." + std::string(-exponent - 1, '0') + digits;
    const std::size_t point = exponent + 1;
    if (digits.size() <= point) return out + digits + std::string(point - digits.size(), '0') + ".0";
    return out + digits.substr(0, point) + "." + digits.substr(point);
}

// The code points of UTF-8 text (nlohmann has checked the encoding when it parsed it).
std::vector<std::uint32_t> code_points(const std::string& s) {
    std::vector<std::uint32_t> out;
    for (std::size_t i = 0; i < s.size();) {
        const unsigned char c = s[i];
        const int extra = c < 0x80 ? 0 : c < 0xe0 ? 1 : c < 0xf0 ? 2 : 3;
        std::uint32_t cp = extra == 0 ? c : extra == 1 ? c & 0x1f : extra == 2 ? c & 0x0f : c & 0x07;
        for (int k = 1; k <= extra && i + k < s.size(); ++k) cp = (cp << 6) | (s[i + k] & 0x3f);
        out.push_back(cp);
        i += 1 + extra;
    }
    return out;
}

// json.dumps of a string (ensure_ascii): printable ASCII as is, the rest escaped.
void dump_string(const std::string& s, std::string& out) {
    out += '"';
    char hex[8];
    auto escape = [&](std::uint32_t unit) {
        std::snprintf(hex, sizeof hex, "\\u%04x", unit);
        out += hex;
    };
    for (std::uint32_t cp : code_points(s)) {
        switch (cp) {
            case '"': out += "\\\""; continue;
            case '\\': out += "\\\\"; continue;
            case '\n': out += "\\n"; continue;
            case '\r': out += "\\r"; continue;
            case '\t': out += "\\t"; continue;
            case '\b': out += "\\b"; continue;
            case '\f': out += "\\f"; continue;
            default: break;
        }
        if (cp >= 0x20 && cp <= 0x7e) {
            out += static_cast<char>(cp);
        } else if (cp > 0xffff) {  // a surrogate pair
            cp -= 0x10000;
            escape(0xd800 | (cp >> 10));
            escape(0xdc00 | (cp & 0x3ff));
        } else {
            escape(cp);
        }
    }
    out += '"';
}

// json.dumps(value, sort_keys=True, separators=(",", ":")): what cdprkit.util.hashing.key_of hashes.
void dump_canonical(const json& v, std::string& out) {
    switch (v.type()) {
        case json::value_t::null: out += "null"; return;
        case json::value_t::boolean: out += v.get<bool>() ? "true" : "false"; return;
        case json::value_t::number_integer: out += std::to_string(v.get<std::int64_t>()); return;
        case json::value_t::number_unsigned: out += std::to_string(v.get<std::uint64_t>()); return;
        case json::value_t::number_float: out += float_repr(v.get<double>()); return;
        case json::value_t::string: dump_string(v.get_ref<const std::string&>(), out); return;
        case json::value_t::array: {
            out += '[';
            bool first = true;
            for (const json& item : v) {
                if (!first) out += ',';
                first = false;
                dump_canonical(item, out);
            }
            out += ']';
            return;
        }
        case json::value_t::object: {  // UTF-8 byte order is code-point order, as Python sorts
            std::vector<std::string> keys;
            for (auto it = v.begin(); it != v.end(); ++it) keys.push_back(it.key());
            std::sort(keys.begin(), keys.end());
            out += '{';
            for (std::size_t k = 0; k < keys.size(); ++k) {
                if (k) out += ',';
                dump_string(keys[k], out);
                out += ':';
                dump_canonical(v.at(keys[k]), out);
            }
            out += '}';
            return;
        }
        default: throw std::runtime_error("unexpected JSON value");
    }
}

std::string key_of(const json& v) {
    std::string text;
    dump_canonical(v, text);
    return sha256_hex(text.data(), text.size());
}

// repr() of a JSON scalar as Python prints it in the format-version message.
std::string py_repr(const json& v) {
    if (v.is_null()) return "None";
    if (v.is_boolean()) return v.get<bool>() ? "True" : "False";
    if (v.is_string()) {
        std::string s = v.get<std::string>(), out = "'";
        for (char c : s) out += c == '\'' ? std::string("\\'") : c == '\\' ? std::string("\\\\") : std::string(1, c);
        return out + "'";
    }
    std::string out;
    dump_canonical(v, out);
    return out;
}

// ---- reading files -------------------------------------------------------------------------------

std::string read_bytes(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error(path + ": cannot be read");
    std::ostringstream text;
    text << in.rdbuf();
    return text.str();
}

std::string short_what(const std::exception& exc) {  // nlohmann's "[json.exception.parse_error.101] ..."
    std::string what = exc.what();
    const std::size_t close = what.find("] ");
    return what.rfind("[json.exception.", 0) == 0 && close != std::string::npos ? what.substr(close + 2) : what;
}

json read_manifest(const std::string& folder) {
    if (!fs::is_directory(folder)) throw Error(folder + ": not a bundle folder (no such directory)");
    const std::string file = join(folder, manifest_name);
    if (!fs::is_regular_file(file))
        throw fail(file, "missing: this folder is not a cdprkit bundle, or the manifest was deleted");
    json manifest;
    try {
        manifest = json::parse(read_bytes(file));
    } catch (const json::exception& exc) {
        throw fail(file, "malformed manifest (truncated or corrupted?): " + short_what(exc));
    }
    if (!manifest.is_object()) throw fail(file, "malformed manifest: expected a JSON object");
    const json version = manifest.contains("format_version") ? manifest["format_version"] : json();
    if (!(version.is_number_integer() && version.get<std::int64_t>() == format_version) &&
        !(version.is_number_float() && version.get<double>() == format_version))
        throw fail(file, "bundle format " + py_repr(version) + ", but this cdprkit (" CDPRKIT_VERSION ") reads format " +
                             std::to_string(format_version) +
                             "; rebuild the bundle with `cdprkit train` or `cdprkit retrain`");
    std::string missing;
    for (const char* key : manifest_keys)
        if (!manifest.contains(key)) missing += (missing.empty() ? "" : ", ") + std::string(key);
    if (!missing.empty()) throw fail(file, "malformed manifest: missing " + missing);
    json rest = manifest;
    rest.erase(self_hash);
    if (manifest[self_hash] != json(key_of(rest)))
        throw fail(file, "manifest checksum mismatch: the manifest was edited or corrupted");
    if (!manifest["files"].is_object()) throw fail(file, "malformed manifest: 'files' must map file names to sha256");
    return manifest;
}

void verify_files(const std::string& folder, const json& manifest) {
    const json& listed = manifest["files"];
    std::set<std::string> present;  // every regular file below the folder, by POSIX relative path
    std::error_code error;
    for (fs::recursive_directory_iterator it(folder, error), end; !error && it != end; it.increment(error))
        if (it->is_regular_file()) present.insert(it->path().lexically_relative(folder).generic_string());
    if (error) throw fail(folder, "cannot list the bundle's files: " + error.message());
    present.erase(manifest_name);
    std::vector<std::string> names;
    for (auto it = listed.begin(); it != listed.end(); ++it) names.push_back(it.key());
    std::sort(names.begin(), names.end());
    for (const std::string& name : names)
        if (!present.count(name)) throw fail(join(folder, name), "missing: listed in the manifest but not in the bundle");
    for (const std::string& name : present)
        if (!listed.contains(name)) throw fail(join(folder, name), "unexpected file: not listed in the manifest");
    for (const char* name : required_files)
        if (!listed.contains(name)) throw fail(join(folder, name), "required bundle file not listed in the manifest");
    for (const std::string& name : names) {
        const std::string path = join(folder, name);
        if (listed[name] != json(sha256_file(path)))
            throw fail(path, "checksum mismatch: the file was changed, truncated or corrupted");
    }
}

// ---- the arrays ----------------------------------------------------------------------------------

std::vector<double> numbers(const json& v, std::size_t count, const char* what) {
    std::vector<double> out;
    std::function<void(const json&)> flatten = [&](const json& x) {
        if (x.is_array())
            for (const json& item : x) flatten(item);
        else if (x.is_number())
            out.push_back(x.get<double>());
        else
            throw std::runtime_error(std::string(what) + ": expected numbers");
    };
    flatten(v);
    if (out.size() != count)
        throw std::runtime_error(std::string(what) + ": expected " + std::to_string(count) + " numbers, got " +
                                 std::to_string(out.size()));
    return out;
}

// safetensors: 8-byte little-endian header size, a JSON header naming each tensor's dtype, shape and
// byte range, then the raw data. The network's are F32 (weights) and F64 (normalisation, skip term).
struct Tensors {
    json header;
    std::string data;  // the bytes after the header
    std::map<std::string, std::pair<std::vector<double>, std::vector<std::int64_t>>> arrays;

    static Tensors read(const std::string& path) {
        const std::uint16_t probe = 1;
        unsigned char low;
        std::memcpy(&low, &probe, 1);
        if (low != 1) throw std::runtime_error("safetensors reading needs a little-endian machine");
        const std::string bytes = read_bytes(path);
        if (bytes.size() < 8) throw std::runtime_error("safetensors file shorter than its header size");
        std::uint64_t size = 0;
        for (int i = 7; i >= 0; --i) size = (size << 8) | static_cast<unsigned char>(bytes[i]);
        if (size > bytes.size() - 8) throw std::runtime_error("safetensors header runs past the end of the file");
        Tensors t;
        t.header = json::parse(bytes.begin() + 8, bytes.begin() + 8 + static_cast<std::ptrdiff_t>(size));
        t.data = bytes.substr(8 + size);
        for (auto it = t.header.begin(); it != t.header.end(); ++it) {
            if (it.key() == "__metadata__") continue;
            const std::string dtype = it.value().at("dtype").get<std::string>();
            const auto shape = it.value().at("shape").get<std::vector<std::int64_t>>();
            const auto range = it.value().at("data_offsets").get<std::vector<std::uint64_t>>();
            const std::size_t width = dtype == "F64" ? 8 : dtype == "F32" ? 4 : 0;
            if (!width) throw std::runtime_error(it.key() + ": dtype " + dtype + " (expected F32 or F64)");
            std::uint64_t count = 1;
            for (std::int64_t d : shape) count *= static_cast<std::uint64_t>(d);
            if (range.size() != 2 || range[0] > range[1] || range[1] > t.data.size() || range[1] - range[0] != count * width)
                throw std::runtime_error(it.key() + ": data offsets do not match its shape");
            std::vector<double> values(count);
            const char* p = t.data.data() + range[0];
            for (std::uint64_t k = 0; k < count; ++k) {
                if (width == 8) {
                    std::memcpy(&values[k], p + 8 * k, 8);
                } else {
                    float f;
                    std::memcpy(&f, p + 4 * k, 4);
                    values[k] = f;
                }
            }
            t.arrays[it.key()] = {std::move(values), shape};
        }
        return t;
    }

    const std::vector<double>& get(const std::string& name, const std::vector<std::int64_t>& shape) const {
        auto it = arrays.find(name);
        if (it == arrays.end()) throw std::runtime_error("missing weights: " + name);
        if (it->second.second != shape) throw std::runtime_error(name + ": wrong shape");
        return it->second.first;
    }
};

// The parent column and last factor of each monomial of degree 2..degree over [1, x_1..x_m], in
// itertools.combinations_with_replacement order (cdprkit/fk/network.py, _monomial_steps).
void monomial_steps(int inputs, int degree, Network& net) {
    std::map<std::vector<int>, int> previous;
    for (int i = 0; i <= inputs; ++i) previous[{i}] = i;
    for (int level = 2; level <= degree; ++level) {
        std::vector<int> t(level, 0), parent, last;
        std::map<std::vector<int>, int> index;
        while (true) {  // non-decreasing tuples in lexicographic order
            index[t] = static_cast<int>(parent.size());
            parent.push_back(previous.at(std::vector<int>(t.begin(), t.end() - 1)));
            last.push_back(t.back());
            int k = level - 1;
            while (k >= 0 && t[k] == inputs) --k;
            if (k < 0) break;
            ++t[k];
            std::fill(t.begin() + k + 1, t.end(), t[k]);
        }
        net.parent.push_back(std::move(parent));
        net.last.push_back(std::move(last));
        previous = std::move(index);
    }
}

Network read_network(const std::string& path) {
    const Tensors t = Tensors::read(path);
    const json meta = t.header.value("__metadata__", json::object());
    if (!meta.contains("cdprkit.network")) throw std::runtime_error("no 'cdprkit.network' architecture in the safetensors metadata");
    const json spec = json::parse(meta["cdprkit.network"].get<std::string>());
    Network net;
    net.inputs = spec.at("inputs").get<int>();
    const int points = spec.at("points").get<int>();
    net.outputs = 3 * points;
    net.groups = spec.at("groups").get<int>();
    net.squared = spec.value("features", std::string("lengths")) == "squared";
    net.activation = Network::activation_named(spec.value("activation", std::string("tanh")));
    const int degree = spec.value("skip_degree", 0);
    if (net.groups != 1 && net.groups != points) throw std::runtime_error("groups must be 1 or the number of reference points");
    const std::int64_t G = net.groups;
    net.widths.push_back(net.inputs);
    for (int h : spec.at("hidden").get<std::vector<int>>()) net.widths.push_back(h);
    net.widths.push_back(net.outputs / net.groups);
    for (std::size_t j = 0; j + 1 < net.widths.size(); ++j) {
        const std::int64_t in = net.widths[j], out = net.widths[j + 1];
        net.weights.push_back(t.get("layers." + std::to_string(j) + ".weight", {G, in, out}));
        net.biases.push_back(t.get("layers." + std::to_string(j) + ".bias", {G, 1, out}));
    }
    net.low = t.get("input.low", {net.inputs});
    net.high = t.get("input.high", {net.inputs});
    net.mean = t.get("output.mean", {net.outputs});
    net.std = t.get("output.std", {net.outputs});
    if (degree) {
        monomial_steps(net.inputs, degree, net);
        const std::int64_t out = net.widths.back();
        net.skip = t.get("skip.weight", {G, net.monomial_count(), out});
        net.residual_scale = t.get("residual.scale", {G, 1, out});
    }
    net.check();
    return net;
}

// numpy's shape of a nested list, as Python prints the tuple: "(4, 3)", "(12,)", "()".
std::string shape_text(const json& v) {
    std::vector<std::size_t> dims;
    for (const json* x = &v; x->is_array(); x = &x->front()) {
        dims.push_back(x->size());
        if (x->empty()) break;
    }
    if (dims.size() == 1) return "(" + std::to_string(dims[0]) + ",)";
    std::string out = "(";
    for (std::size_t k = 0; k < dims.size(); ++k) out += (k ? ", " : "") + std::to_string(dims[k]);
    return out + ")";
}

double or_nan(bool ok, double v) { return ok ? v : std::numeric_limits<double>::quiet_NaN(); }

// PoseResult (the solver's, with its boxes) -> the public Result, with NaN where there is no pose
// (the enclose path's fit is a pose without an enclosure for inconsistent).
void fill(const PoseResult& r, Result& out) {
    const bool pose = r.has_pose || r.has_fit;
    out.status = r.status;
    out.has_pose = pose;
    for (int k = 0; k < 3; ++k) {
        out.position[k] = or_nan(pose, r.position[k]);
        out.position_min[k] = or_nan(r.has_pose, r.position_box[2 * k]);
        out.position_max[k] = or_nan(r.has_pose, r.position_box[2 * k + 1]);
    }
    for (int k = 0; k < 9; ++k) out.rotation[k] = or_nan(pose, r.rotation[k]);
    out.time_s = r.time_s;
    out.network_time_s = r.network_time_s;
    out.max_residual = or_nan(pose, r.max_residual);
    out.boxes = r.boxes;
    out.tracked = r.tracked;
    out.injective = r.injective;
    out.worst_cable = r.worst_cable;
    out.reason.assign(r.reason);  // keeps out's buffer when it is large enough
}

// The per-cell bound of manifest["bounds"]["cells"] (cdprkit/fk/cell_bound.py, to_dict), empty
// when the bundle was calibrated without cells; the same lookup as Python's, in PoseSolver.
CellBound read_cells(const json& manifest, const std::string& file) {
    CellBound cells;
    const json& b = manifest["bounds"];
    if (!b.is_object() || !b.contains("cells") || b["cells"].is_null()) return cells;
    try {
        const json& c = b["cells"];
        const std::vector<double> lower = numbers(c.at("lower"), 3, "lower"), upper = numbers(c.at("upper"), 3, "upper");
        std::size_t count = 1;
        for (int d = 0; d < 3; ++d) {
            cells.lower[d] = lower[d];
            cells.upper[d] = upper[d];
            cells.shape[d] = c.at("shape").at(d).get<int>();
            if (cells.shape[d] < 1) throw std::invalid_argument("cell shape must be positive");
            count *= std::size_t(cells.shape[d]);
        }
        const json& bound = c.at("bound");
        if (!bound.is_array() || bound.size() != count) throw std::invalid_argument("cell count does not match the shape");
        for (const json& v : bound)
            cells.bound.push_back(v.is_null() ? std::numeric_limits<double>::quiet_NaN() : v.get<double>());
    } catch (const std::exception& exc) {
        throw fail(file, std::string("malformed per-cell bound: ") + short_what(exc));
    }
    return cells;
}

}  // namespace

namespace detail {

struct BundleData {
    std::string path, name;
    int m = 0, f = 0;
    std::shared_ptr<const PoseSolver> solver;
    SolverParams params;  // the certified method's defaults (core.json, the geometry's tolerance)
};

struct TrackerData {
    std::shared_ptr<const BundleData> bundle;
    PoseTracker tracker;
    PoseResult result;  // reused from call to call
    SolverParams params;  // the bundle's, with reuse_rows (nearby poses: the last square subsystem)
    TrackerData(std::shared_ptr<const BundleData> b, double v, double w)
        : bundle(std::move(b)), tracker(bundle->solver, v, w), params(bundle->params) {
        params.reuse_rows = true;
        result.reason.reserve(reason_capacity);  // swapped with the tracker's fallback result: both keep room
    }
};

}  // namespace detail

Bundle Bundle::load(const std::string& path, const Options& options) {
    if (options.tolerance && !(std::isfinite(*options.tolerance) && *options.tolerance >= 0.0)) {
        const double v = *options.tolerance;
        std::ostringstream text;
        if (std::isnan(v)) text << "nan";
        else if (std::isinf(v)) text << (v > 0 ? "inf" : "-inf");
        else text << v;
        throw Error("tolerance must be a finite number >= 0, got " + text.str());
    }
    const std::string folder = pure_path(path);
    const json manifest = read_manifest(folder);
    verify_files(folder, manifest);
    const std::string core_file = join(folder, core_name);
    json core;
    try {
        core = json::parse(read_bytes(core_file));
    } catch (const json::exception& exc) {
        throw fail(core_file, "malformed (truncated or corrupted?): " + short_what(exc));
    }
    const json& geometry_sha = manifest["geometry"].is_object() && manifest["geometry"].contains("sha256")
                                   ? manifest["geometry"]["sha256"] : json();
    if (!core.is_object() || !core.contains("geometry") || json(key_of(core["geometry"])) != geometry_sha)
        throw fail(core_file, "its canonical numbers do not match the manifest's geometry sha256");

    auto data = std::make_shared<detail::BundleData>();
    data->path = folder;
    std::vector<double> anchors, platform, body, conversion, pos_lo, pos_hi, ang_lo, ang_hi, bound;
    int handedness = 0;
    Network network;
    double widening = 4.0;
    int split = 4;
    try {
        const json& g = core.at("geometry");
        data->name = g.at("name").get<std::string>();
        const json& cables = g.at("cables");
        data->m = static_cast<int>(cables.size());
        for (const json& c : cables) {
            for (double v : numbers(c.at("anchor"), 3, "anchor")) anchors.push_back(v);
            for (double v : numbers(c.at("platform"), 3, "platform")) platform.push_back(v);
        }
        const json& w = g.at("workspace");
        pos_lo = numbers(w.at("position_min"), 3, "position_min");
        pos_hi = numbers(w.at("position_max"), 3, "position_max");
        ang_lo = numbers(core.at("workspace_radians").at("rotation_min"), 3, "rotation_min");
        ang_hi = numbers(core.at("workspace_radians").at("rotation_max"), 3, "rotation_max");
        const json& certified = core.at("certified");
        data->params.accuracy = certified.at("accuracy").get<double>();
        data->params.fast_proof = certified.at("fast_proof").get<bool>();
        data->params.tolerance = options.tolerance ? *options.tolerance : g.at("cable_length_tolerance").get<double>();
        data->params.enclose = encloses(data->m, data->params.tolerance);  // as Python's certified method
        widening = certified.at("widening").get<double>();
        split = certified.at("workspace_split").get<int>();

        const json reference = json::parse(read_bytes(join(folder, "reference_points.json")));
        data->f = static_cast<int>(reference.at("indices").size());
        body = numbers(reference.at("points"), 3 * std::size_t(data->f), "points");
        conversion = numbers(reference.at("conversion"), std::size_t(data->m) * data->f, "conversion");
        handedness = reference.at("handedness").get<int>();
        network = read_network(join(folder, "network.safetensors"));
    } catch (const std::exception& exc) {  // checksums matched: a writer bug or a hand-made manifest
        throw fail(folder, "cannot read the bundle's arrays: " + short_what(exc));
    }
    const json per = manifest["bounds"].is_object() ? manifest["bounds"].value("per_coordinate", json()) : json();
    try {
        bound = numbers(per, 3 * std::size_t(data->f), "bounds");
    } catch (const std::exception&) {
        bound.clear();
    }
    if (bound.empty() || shape_text(per) != "(" + std::to_string(data->f) + ", 3)" || network.outputs != 3 * data->f)
        throw fail(join(folder, manifest_name), "bounds " + shape_text(per) + " / network do not match " +
                                                    std::to_string(data->f) + " reference points");
    if (network.inputs != data->m)
        throw fail(join(folder, "network.safetensors"), "network takes " + std::to_string(network.inputs) +
                                                           " lengths, the robot has " + std::to_string(data->m) + " cables");
    CellBound cells = read_cells(manifest, join(folder, manifest_name));
    try {
        FKModel model = FKModel::build(data->m, data->f, anchors.data(), platform.data(), conversion.data(), body.data(),
                                       handedness);
        Box workspace = pose_region_box(model, pos_lo.data(), pos_hi.data(), ang_lo.data(), ang_hi.data(), split);
        data->solver = std::make_shared<const PoseSolver>(std::move(model), std::move(network), std::move(platform),
                                                          std::move(bound), std::move(workspace), widening,
                                                          std::move(cells));
    } catch (const std::exception& exc) {
        throw fail(folder, std::string("cannot build the solver: ") + exc.what());
    }
    return Bundle(std::move(data));
}

void Bundle::solve(const double* lengths, Result& out) const {
    fill(data_->solver->solve_buffered(lengths, data_->params), out);
}

Tracker Bundle::tracker(double max_speed, double max_angular_speed) const {
    try {
        return Tracker(std::make_unique<detail::TrackerData>(data_, max_speed, max_angular_speed));
    } catch (const std::invalid_argument& exc) {
        throw Error(exc.what());
    }
}

int Bundle::num_cables() const { return data_->m; }
double Bundle::tolerance() const { return data_->params.tolerance; }
int Bundle::reference_points() const { return data_->f; }
const std::string& Bundle::name() const { return data_->name; }
const std::string& Bundle::path() const { return data_->path; }

Tracker::Tracker(std::unique_ptr<detail::TrackerData> data) : data_(std::move(data)) {}
Tracker::Tracker(Tracker&&) noexcept = default;
Tracker& Tracker::operator=(Tracker&&) noexcept = default;
Tracker::~Tracker() = default;

void Tracker::solve(const double* lengths, double t, Result& out) {
    data_->tracker.solve(lengths, t, data_->params, data_->result);
    fill(data_->result, out);
}

void Tracker::reset() { data_->tracker.reset(); }

std::string file_sha256(const std::string& path) {
    try {
        return sha256_file(path);
    } catch (const std::runtime_error& exc) {
        throw Error(exc.what());
    }
}

}  // namespace cdprkit

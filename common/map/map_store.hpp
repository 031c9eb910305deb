// The terrain map database file: save/load an AttitudeMap as an SQLite file
// (schema in docs/FORMATS.md, "Terrain map database").
#pragma once

#include <cstdint>
#include <string>

#include "core/status.hpp"
#include "map/attitude_map.hpp"

namespace terraloc {

/// Format identifier stored in meta.format, and the schema this build writes.
/// Version 2 adds the per-sample pass-to-pass pitch variance (profiles of
/// kind 'pitch_var') and the mismatch model (meta.mismatch_*); version 1
/// files still load (no variance, no model).
inline constexpr const char* kMapFormat = "terraloc-map";
inline constexpr int kMapSchemaVersion = 2;

/// Writes `map` to `path` (replacing it; written to path + ".tmp" and renamed).
/// `description` goes into meta.description. Returns the file size in bytes.
Result<std::uintmax_t> save_map(const AttitudeMap& map, const std::string& path,
                                const std::string& description = "");

/// Reads a map written by save_map(). Refuses, with a message naming the
/// problem: a missing file, a non-SQLite or corrupt/truncated file, an SQLite
/// file that is not a terraloc map, another schema version, a CRC-32
/// mismatch of any blob, and inconsistent counts or topology.
Result<AttitudeMap> load_map(const std::string& path);

/// The map a `--map` value names: "builtin" is default_map(), anything else a
/// file for load_map().
Result<AttitudeMap> open_map(const std::string& builtin_or_path);

/// Reads only the meta table (key → value), for `terraloc map info`.
Result<std::vector<std::pair<std::string, std::string>>> read_map_meta(const std::string& path);

}  // namespace terraloc

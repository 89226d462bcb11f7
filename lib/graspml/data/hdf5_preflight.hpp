#pragma once
/// The preflight check of an untrusted HDF5 file: before a grasp-ml reader
/// opens a file in-process, a forked child process (util/isolate.hpp) lets
/// libhdf5 parse the whole structure — superblock, every object header and
/// attribute, every variable-length string (the global heap), and the numeric
/// data up to a budget — and grasp-ml reads the file only if that child
/// finished. Debian's libhdf5 1.10.8 crashes (SIGSEGV in H5HG_read) or loops
/// forever (H5C_protect) on some corrupt files; the reproducers are in
/// tests/fuzz/known-libhdf5/. With the preflight such a file is a clear
/// FormatError naming the file, exit code 1, instead of a crash of grasp-ml
/// (and of whatever it was writing at the time). docs/reliability.md.
///
/// Settings (environment):
///   GRASPML_HDF5_PREFLIGHT=0           skip the check (e.g. to debug in-process)
///   GRASPML_HDF5_PREFLIGHT_TIMEOUT=S   seconds the child may take (default 10 + 1 per 100 MB)
///   GRASPML_HDF5_PREFLIGHT_BYTES=B     numeric data the child reads (default 16 MiB;
///                                      metadata and strings are always read whole)
#include <cstdint>
#include <string>
#include <string_view>

namespace graspml::data::h5 {

/// Throws FormatError(name, ...) if libhdf5 crashes or hangs parsing the file
/// at `path`. HDF5 errors the walk meets are not reported here: the reader
/// that follows names them precisely. A file already checked unchanged (same
/// device, inode, size and modification time) in this process is not checked
/// again.
void preflight(const std::string& path, const std::string& name);
/// The same for an HDF5 file image in memory (a file read from stdin).
void preflight_image(std::string_view image, const std::string& name);

/// The walk itself, in-process (what the child runs): open the file at `path`
/// (or the image, if not null) and read everything as described above.
/// Returns the number of objects visited.
std::size_t walk_structure(const std::string& path, const std::string_view* image, std::uint64_t numeric_budget);

}  // namespace graspml::data::h5

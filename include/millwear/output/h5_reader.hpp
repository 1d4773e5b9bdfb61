#pragma once
/// \file
/// A result file read on one process (plain HDF5, no MPI): for tools and inputs that any rank may
/// read on its own (lifters.from, `millwear wear --energy-h5`). Errors are mw::InputError naming
/// the file and the dataset or attribute. Collective reading is output::H5File.
#include "millwear/core/types.hpp"

#include <hdf5.h>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace mw::output {

class H5Reader {
public:
    /// Opens `path` read-only; `key` names what gave the file in an error about the file itself
    /// (e.g. "lifters.from", "--energy-h5").
    H5Reader(const std::filesystem::path& path, const std::string& key);
    ~H5Reader();
    H5Reader(const H5Reader&) = delete;
    H5Reader& operator=(const H5Reader&) = delete;

    /// Whether every link on `path` ("/a/b/c") exists.
    bool exists(const std::string& path) const;
    /// The dataset as doubles (row-major) with its shape in `dims`; InputError when it is
    /// missing or not numeric.
    std::vector<Real> read(const std::string& path, std::vector<hsize_t>& dims) const;
    /// A numeric attribute of `obj`, absent when there is none.
    std::optional<Real> attr_double(const std::string& obj, const char* name) const;
    const std::string& name() const noexcept { return name_; }

private:
    std::string name_;
    hid_t id_ = -1;
};

} // namespace mw::output

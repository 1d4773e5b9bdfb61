#include "millwear/output/h5_reader.hpp"

#include "millwear/core/error.hpp"

#include <algorithm>

namespace mw::output {

H5Reader::H5Reader(const std::filesystem::path& path, const std::string& key)
    : name_(path.string()) {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    if (H5Fis_hdf5(name_.c_str()) <= 0) throw InputError(name_, key, "not an HDF5 result file");
    id_ = H5Fopen(name_.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    if (id_ < 0) throw InputError(name_, key, "cannot open the result file");
}

H5Reader::~H5Reader() {
    H5Fclose(id_);
}

bool H5Reader::exists(const std::string& path) const {
    // every link on the way must exist (H5Lexists fails on a missing parent)
    for (std::size_t pos = 1;; ++pos) {
        pos = path.find('/', pos);
        const std::string part = path.substr(0, pos);
        if (H5Lexists(id_, part.c_str(), H5P_DEFAULT) <= 0) return false;
        if (pos == std::string::npos) return true;
    }
}

std::vector<Real> H5Reader::read(const std::string& path, std::vector<hsize_t>& dims) const {
    if (!exists(path)) throw InputError(name_, path, "dataset missing");
    const hid_t d = H5Dopen2(id_, path.c_str(), H5P_DEFAULT);
    if (d < 0) throw InputError(name_, path, "cannot open the dataset");
    const hid_t sp = H5Dget_space(d);
    const int rank = H5Sget_simple_extent_ndims(sp);
    dims.assign(static_cast<std::size_t>(std::max(rank, 0)), 0);
    H5Sget_simple_extent_dims(sp, dims.data(), nullptr);
    hsize_t total = 1;
    for (auto x : dims) total *= x;
    std::vector<Real> v(total);
    const herr_t e = H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
    H5Sclose(sp);
    H5Dclose(d);
    if (e < 0) throw InputError(name_, path, "cannot be read as numbers");
    return v;
}

std::optional<Real> H5Reader::attr_double(const std::string& obj, const char* name) const {
    if (!exists(obj) || H5Aexists_by_name(id_, obj.c_str(), name, H5P_DEFAULT) <= 0)
        return std::nullopt;
    const hid_t a = H5Aopen_by_name(id_, obj.c_str(), name, H5P_DEFAULT, H5P_DEFAULT);
    Real v = 0;
    const herr_t e = a < 0 ? -1 : H5Aread(a, H5T_NATIVE_DOUBLE, &v);
    if (a >= 0) H5Aclose(a);
    if (e < 0) throw InputError(name_, obj + " " + name, "cannot be read as a number");
    return v;
}

} // namespace mw::output

#include "millwear/output/h5file.hpp"

#include "millwear/core/error.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <limits>
#include <memory>
#include <numeric>
#include <stdexcept>
#include <type_traits>
#include <unistd.h>
#include <utility>

namespace mw::output {

namespace fs = std::filesystem;

IdBlock id_block(std::int64_t n_total, int size, int rank) noexcept {
    const std::int64_t base = n_total / size;
    const std::int64_t rem = n_total % size;
    const std::int64_t r = rank;
    const std::int64_t begin = r * base + std::min(r, rem);
    return {begin, begin + base + (r < rem ? 1 : 0)};
}

int id_owner(std::int64_t id, std::int64_t n_total, int size) noexcept {
    const std::int64_t base = n_total / size;
    const std::int64_t rem = n_total % size;
    const std::int64_t big = rem * (base + 1); // ids held by the first `rem` ranks
    if (id < big) return static_cast<int>(id / (base + 1));
    return static_cast<int>(rem + (id - big) / base);
}

namespace {

template <class T> struct H5Traits;
template <> struct H5Traits<double> {
    static hid_t mem() { return H5T_NATIVE_DOUBLE; }
    static hid_t file() { return H5T_IEEE_F64LE; }
    static MPI_Datatype mpi() { return MPI_DOUBLE; }
};
template <> struct H5Traits<std::int64_t> {
    static hid_t mem() { return H5T_NATIVE_INT64; }
    static hid_t file() { return H5T_STD_I64LE; }
    static MPI_Datatype mpi() { return MPI_INT64_T; }
};

/// True on every rank iff `ok` is true on every rank.
bool all_ok(MPI_Comm comm, bool ok) {
    int in = ok ? 1 : 0;
    int out = 0;
    MPI_Allreduce(&in, &out, 1, MPI_INT, MPI_MIN, comm);
    return out == 1;
}

Hid plist(hid_t cls) {
    return Hid(H5Pcreate(cls), H5Pclose);
}

Hid collective_xfer() {
    Hid p = plist(H5P_DATASET_XFER);
    H5Pset_dxpl_mpio(p.get(), H5FD_MPIO_COLLECTIVE);
    return p;
}

/// Selects rows [first, first + n) x [0, ncomp) of a 2-D file space and the whole [n, ncomp]
/// memory space, or nothing in both when n = 0 (a rank with no rows still takes part in the
/// collective call).
void select_rows(hid_t file_space, hid_t mem_space, hsize_t first, hsize_t n, hsize_t ncomp) {
    if (n == 0) {
        H5Sselect_none(file_space);
        H5Sselect_none(mem_space);
        return;
    }
    const std::array<hsize_t, 2> start{first, 0}, count{n, ncomp};
    H5Sselect_hyperslab(file_space, H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr);
}

Hid string_type(std::size_t len) {
    Hid t(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(t.get(), std::max<std::size_t>(len, 1));
    H5Tset_strpad(t.get(), H5T_STR_NULLPAD);
    H5Tset_cset(t.get(), H5T_CSET_UTF8);
    return t;
}

std::string parent_of(const std::string& path) {
    const auto pos = path.find_last_of('/');
    if (pos == std::string::npos || pos == 0) return "/";
    return path.substr(0, pos);
}

/// Every element of `v` fits an int (MPI counts).
bool fits_int(std::int64_t v) {
    return v >= 0 && v <= std::numeric_limits<int>::max();
}

} // namespace

/// Buffers of the row redistribution: four buffers of a round's rows (the ids and rows sent, and
/// the ids and rows received, the rows then put in id order where they lie; docs/performance.md
/// §5). Trajectory frames keep them from round to round and frame to frame;
/// a one-off write lets them go at its end.
struct RowScratch {
    template <class T> struct Rows { std::vector<T> send, recv; };
    std::vector<GlobalId> send_ids, recv_ids;
    Rows<double> d;
    Rows<std::int64_t> i;
    template <class T> Rows<T>& rows() {
        if constexpr (std::is_same_v<T, double>)
            return d;
        else
            return i;
    }
};

namespace {

/// Puts the `rows` (ncomp values each) in the order of their `ids` (0..n-1 when they are a
/// permutation) where they lie, following the permutation's cycles: every swap puts one row in
/// its place. Returns false (the order then undefined) when an id is out of range or repeated.
template <class T>
bool place_in_id_order(std::span<GlobalId> ids, std::span<T> rows, std::size_t nc) {
    const auto n = static_cast<GlobalId>(ids.size());
    for (const GlobalId k : ids)
        if (k < 0 || k >= n) return false;
    for (std::size_t i = 0; i < ids.size(); ++i) {
        while (ids[i] != static_cast<GlobalId>(i)) {
            const auto k = static_cast<std::size_t>(ids[i]);
            if (ids[k] == ids[i]) return false; // its place is taken by the same id
            std::swap_ranges(rows.begin() + static_cast<std::ptrdiff_t>(i * nc),
                             rows.begin() + static_cast<std::ptrdiff_t>((i + 1) * nc),
                             rows.begin() + static_cast<std::ptrdiff_t>(k * nc));
            std::swap(ids[i], ids[k]);
        }
    }
    return true;
}

/// The rows whose ids lie in the round [g0, g0 + len) sent to the owners of their id blocks
/// (id_block(len, size, .) of the round), converted to T on the way. Returns this rank's block
/// of the round in id order (a buffer of `scratch`, valid until the next call) and sets `ok` to
/// whether every id of the block arrived exactly once (the caller checks it collectively).
/// Packs straight from the caller's rows: no copy of the round's rows before the send.
template <class T, class S>
const std::vector<T>& redistribute(MPI_Comm comm, int size, int rank, IdView ids,
                                   std::span<const S> rows, int ncomp, std::int64_t g0,
                                   std::int64_t len, RowScratch& scratch, bool& ok) {
    const std::size_t nc = static_cast<std::size_t>(ncomp);
    auto& buf = scratch.rows<T>();
    const auto in_round = [&](std::size_t i) { return ids[i] >= g0 && ids[i] < g0 + len; };
    // pack row i at place p of ids `to_ids` and rows `to_rows`
    const auto pack = [&](std::size_t i, std::size_t p, std::vector<GlobalId>& to_ids,
                          std::vector<T>& to_rows) {
        to_ids[p] = ids[i] - g0;
        for (std::size_t q = 0; q < nc; ++q) to_rows[p * nc + q] = static_cast<T>(rows[i * nc + q]);
    };
    if (size == 1) { // one rank: packed straight into the received rows
        std::size_t n = 0;
        for (std::size_t i = 0; i < ids.size(); ++i) n += in_round(i) ? 1 : 0;
        scratch.recv_ids.resize(n);
        buf.recv.resize(n * nc);
        std::size_t p = 0;
        for (std::size_t i = 0; i < ids.size(); ++i)
            if (in_round(i)) pack(i, p++, scratch.recv_ids, buf.recv);
        ok = static_cast<std::int64_t>(n) == len &&
             place_in_id_order<T>(scratch.recv_ids, buf.recv, nc);
        return buf.recv;
    }
    std::vector<int> send_n(static_cast<std::size_t>(size), 0);
    for (std::size_t i = 0; i < ids.size(); ++i)
        if (in_round(i)) ++send_n[static_cast<std::size_t>(id_owner(ids[i] - g0, len, size))];
    std::vector<int> recv_n(static_cast<std::size_t>(size), 0);
    MPI_Alltoall(send_n.data(), 1, MPI_INT, recv_n.data(), 1, MPI_INT, comm);
    std::vector<int> send_off(static_cast<std::size_t>(size), 0);
    std::vector<int> recv_off(static_cast<std::size_t>(size), 0);
    std::exclusive_scan(send_n.begin(), send_n.end(), send_off.begin(), 0);
    std::exclusive_scan(recv_n.begin(), recv_n.end(), recv_off.begin(), 0);
    const std::int64_t n_send = std::accumulate(send_n.begin(), send_n.end(), std::int64_t{0});
    const std::int64_t n_recv = std::accumulate(recv_n.begin(), recv_n.end(), std::int64_t{0});

    scratch.send_ids.resize(static_cast<std::size_t>(n_send));
    buf.send.resize(static_cast<std::size_t>(n_send) * nc);
    {
        std::vector<int> pos = send_off;
        for (std::size_t i = 0; i < ids.size(); ++i) {
            if (!in_round(i)) continue;
            const auto o = static_cast<std::size_t>(id_owner(ids[i] - g0, len, size));
            pack(i, static_cast<std::size_t>(pos[o]++), scratch.send_ids, buf.send);
        }
    }
    scratch.recv_ids.resize(static_cast<std::size_t>(n_recv));
    MPI_Alltoallv(scratch.send_ids.data(), send_n.data(), send_off.data(), MPI_INT64_T,
                  scratch.recv_ids.data(), recv_n.data(), recv_off.data(), MPI_INT64_T, comm);
    std::vector<int> send_nc(send_n), send_offc(send_off), recv_nc(recv_n), recv_offc(recv_off);
    for (auto* v : {&send_nc, &send_offc, &recv_nc, &recv_offc})
        for (int& x : *v) x *= ncomp;
    buf.recv.resize(static_cast<std::size_t>(n_recv) * nc);
    MPI_Alltoallv(buf.send.data(), send_nc.data(), send_offc.data(), H5Traits<T>::mpi(),
                  buf.recv.data(), recv_nc.data(), recv_offc.data(), H5Traits<T>::mpi(), comm);

    const IdBlock blk = id_block(len, size, rank);
    for (GlobalId& k : scratch.recv_ids) k -= blk.begin;
    ok = n_recv == blk.end - blk.begin && place_in_id_order<T>(scratch.recv_ids, buf.recv, nc);
    return buf.recv;
}

/// Values [first, first + n) of row `row` of the 2-D dataset `d`: its file space with them
/// selected, and a memory space of n values.
std::pair<Hid, Hid> row_part(hid_t d, hsize_t row, hsize_t first, hsize_t n) {
    Hid fs(H5Dget_space(d), H5Sclose);
    const std::array<hsize_t, 2> start{row, first}, count{1, n};
    H5Sselect_hyperslab(fs.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr);
    Hid ms(H5Screate_simple(1, &n, nullptr), H5Sclose);
    return {std::move(fs), std::move(ms)};
}

/// Rows of a by-id write round over all ranks: each rank writes at most 48 KiB of rows a
/// round (6,144 values; 256 rows at least).
std::int64_t write_round(int ncomp, int size) {
    return std::max<std::int64_t>(256, 6144 / static_cast<std::int64_t>(ncomp)) * size;
}

/// Selects the block [start, start + count) of the file space `space` and returns a memory space
/// of shape `count`; a rank with no rows (count[row_axis] = 0) selects nothing in either, and
/// still takes part in the collective write.
Hid select_rows(hid_t space, const std::vector<hsize_t>& start, const std::vector<hsize_t>& count,
                std::size_t row_axis) {
    Hid mem(H5Screate_simple(static_cast<int>(count.size()), count.data(), nullptr), H5Sclose);
    if (count[row_axis] == 0) {
        H5Sselect_none(space);
        H5Sselect_none(mem.get());
    } else {
        H5Sselect_hyperslab(space, H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr);
    }
    return mem;
}

/// Checks the arguments of a by-id operation on this rank: sizes consistent, ids in range.
bool rows_valid(IdView ids, std::size_t n_values, int ncomp, std::int64_t n_total) {
    if (ncomp < 1 || n_total < 0) return false;
    if (n_values != ids.size() * static_cast<std::size_t>(ncomp)) return false;
    if (!fits_int(static_cast<std::int64_t>(n_values))) return false;
    for (std::size_t i = 0; i < ids.size(); ++i)
        if (!(ids[i] >= 0 && ids[i] < n_total)) return false;
    return true;
}

std::vector<hsize_t> row_dims(std::int64_t n_total, int ncomp) {
    if (ncomp == 1) return {static_cast<hsize_t>(n_total)};
    return {static_cast<hsize_t>(n_total), static_cast<hsize_t>(ncomp)};
}

} // namespace

// ---------------------------------------------------------------------------------------------
// construction, commit, destruction

H5File::H5File(MPI_Comm comm, fs::path final_path, fs::path open_path, Hid file, bool writable)
    : comm_(comm)
    , final_(std::move(final_path))
    , open_path_(std::move(open_path))
    , file_(std::move(file))
    , writable_(writable)
    , scratch_(std::make_unique<RowScratch>()) {
    MPI_Comm_rank(comm_, &rank_);
    MPI_Comm_size(comm_, &size_);
}

H5File::H5File(H5File&& o) noexcept
    : comm_(o.comm_)
    , rank_(o.rank_)
    , size_(o.size_)
    , final_(std::move(o.final_))
    , open_path_(std::move(o.open_path_))
    , file_(std::move(o.file_))
    , writable_(o.writable_)
    , committed_(o.committed_)
    , released_(o.released_)
    , moved_from_(o.moved_from_)
    , scratch_(std::move(o.scratch_)) {
    o.moved_from_ = true;
}

H5File H5File::create_atomic(MPI_Comm comm, const fs::path& final_path) {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); // errors become exceptions, not stderr noise
    int rank = 0;
    MPI_Comm_rank(comm, &rank);
    fs::path tmp = final_path;
    tmp += ".tmp";
    if (rank == 0) {
        std::error_code ec;
        fs::remove(tmp, ec); // a stale tmp of a killed run; its final file is left alone
    }
    MPI_Barrier(comm);
    Hid fapl = plist(H5P_FILE_ACCESS);
    H5Pset_fapl_mpio(fapl.get(), comm, MPI_INFO_NULL);
    Hid f(H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()), H5Fclose);
    if (!all_ok(comm, static_cast<bool>(f))) {
        throw InputError(final_path.string(), "output.file",
                         fmt::format("cannot create '{}' (does the folder exist and is it "
                                     "writable?)",
                                     tmp.string()));
    }
    return H5File(comm, final_path, tmp, std::move(f), true);
}

H5File H5File::open_read(MPI_Comm comm, const fs::path& path) {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    int rank = 0;
    MPI_Comm_rank(comm, &rank);
    int state = 0; // 0 ok, 1 missing, 2 not HDF5
    if (rank == 0) {
        std::error_code ec;
        if (!fs::is_regular_file(path, ec))
            state = 1;
        else if (H5Fis_hdf5(path.c_str()) <= 0)
            state = 2;
    }
    MPI_Bcast(&state, 1, MPI_INT, 0, comm);
    if (state == 1) throw InputError(path.string(), "", "file not found (expected an HDF5 file)");
    if (state == 2) throw InputError(path.string(), "", "not an HDF5 file");
    Hid fapl = plist(H5P_FILE_ACCESS);
    H5Pset_fapl_mpio(fapl.get(), comm, MPI_INFO_NULL);
    Hid f(H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl.get()), H5Fclose);
    if (!all_ok(comm, static_cast<bool>(f)))
        throw InputError(path.string(), "", "cannot open the HDF5 file (corrupt or unreadable)");
    return H5File(comm, path, path, std::move(f), false);
}

H5File H5File::create_atomic_from(MPI_Comm comm, const fs::path& final_path, const fs::path& seed) {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    int rank = 0;
    MPI_Comm_rank(comm, &rank);
    fs::path tmp = final_path;
    tmp += ".tmp";
    int state = 0; // 0 ok, 1 missing, 2 not HDF5, 3 copy failed
    std::string err;
    if (rank == 0) {
        std::error_code ec;
        if (!fs::is_regular_file(seed, ec)) {
            state = 1;
        } else if (H5Fis_hdf5(seed.c_str()) <= 0) {
            state = 2;
        } else {
            fs::copy_file(seed, tmp, fs::copy_options::overwrite_existing, ec);
            if (ec) {
                state = 3;
                err = ec.message();
            }
        }
    }
    MPI_Bcast(&state, 1, MPI_INT, 0, comm);
    if (state == 1)
        throw InputError(seed.string(), "--resume",
                         "file not found (the trajectory "
                         "frames of the checkpoint)");
    if (state == 2) throw InputError(seed.string(), "--resume", "not an HDF5 file");
    if (state == 3)
        throw InputError(
            final_path.string(), "output.file",
            fmt::format("cannot copy '{}' to '{}': {}", seed.string(), tmp.string(), err));
    Hid fapl = plist(H5P_FILE_ACCESS);
    H5Pset_fapl_mpio(fapl.get(), comm, MPI_INFO_NULL);
    Hid f(H5Fopen(tmp.c_str(), H5F_ACC_RDWR, fapl.get()), H5Fclose);
    if (!all_ok(comm, static_cast<bool>(f)))
        throw InputError(seed.string(), "--resume",
                         "cannot open the copy of this HDF5 file read-write (corrupt?)");
    return H5File(comm, final_path, tmp, std::move(f), true);
}

void H5File::copy_atomic(MPI_Comm comm, const fs::path& src, const fs::path& dst) {
    int rank = 0;
    MPI_Comm_rank(comm, &rank);
    int status = 0;
    std::string err;
    if (rank == 0) {
        fs::path tmp = dst;
        tmp += ".tmp";
        std::error_code ec;
        fs::copy_file(src, tmp, fs::copy_options::overwrite_existing, ec);
        if (ec) {
            status = 1;
            err = ec.message();
        }
        if (status == 0) {
            const int fd = ::open(tmp.c_str(), O_RDONLY);
            if (fd < 0 || ::fsync(fd) != 0) {
                status = 2;
                err = std::strerror(errno);
            }
            if (fd >= 0) ::close(fd);
        }
        if (status == 0 && std::rename(tmp.c_str(), dst.c_str()) != 0) {
            status = 3;
            err = std::strerror(errno);
        }
        if (status == 0) {
            fs::path dir = dst.parent_path();
            if (dir.empty()) dir = ".";
            const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
            if (dfd >= 0) {
                ::fsync(dfd);
                ::close(dfd);
            }
        } else {
            fs::remove(tmp, ec);
        }
    }
    MPI_Bcast(&status, 1, MPI_INT, 0, comm);
    if (status != 0) {
        int len = static_cast<int>(err.size());
        MPI_Bcast(&len, 1, MPI_INT, 0, comm);
        err.resize(static_cast<std::size_t>(len));
        MPI_Bcast(err.data(), len, MPI_CHAR, 0, comm);
        throw RunFailure(
            fmt::format("{}: copying '{}' failed: {}", dst.string(), src.string(), err));
    }
}

void H5File::flush() {
    require_writable("flush");
    if (released_) return; // closed: everything written is on disk already
    const bool ok = H5Fflush(file_.get(), H5F_SCOPE_GLOBAL) >= 0;
    if (!all_ok(comm_, ok)) fail("flushing the file failed");
}

void H5File::release() {
    require_writable("release");
    if (released_) return;
    const bool ok = file_.reset() >= 0;
    released_ = true;
    if (!all_ok(comm_, ok)) fail("closing the file failed");
}

hid_t H5File::fid() const {
    if (!released_) return file_.get();
    Hid fapl = plist(H5P_FILE_ACCESS);
    H5Pset_fapl_mpio(fapl.get(), comm_, MPI_INFO_NULL);
    Hid f(H5Fopen(open_path_.c_str(), writable_ ? H5F_ACC_RDWR : H5F_ACC_RDONLY, fapl.get()),
          H5Fclose);
    if (!all_ok(comm_, static_cast<bool>(f)))
        fail(fmt::format("opening '{}' again failed (removed or changed while the run was "
                         "going on?)",
                         open_path_.string()));
    file_ = std::move(f);
    released_ = false;
    return file_.get();
}

void H5File::commit() {
    require_writable("commit");
    bool ok = true; // a released file was closed (and checked) by release()
    if (!released_) {
        ok = H5Fflush(file_.get(), H5F_SCOPE_GLOBAL) >= 0;
        ok = (file_.reset() >= 0) && ok;
    }
    released_ = false;
    ok = all_ok(comm_, ok);
    int status = ok ? 0 : 1;
    std::string err;
    if (rank_ == 0 && ok) {
        const int fd = ::open(open_path_.c_str(), O_RDONLY);
        if (fd < 0 || ::fsync(fd) != 0) {
            status = 2;
            err = std::strerror(errno);
        }
        if (fd >= 0) ::close(fd);
        if (status == 0 && std::rename(open_path_.c_str(), final_.c_str()) != 0) {
            status = 3;
            err = std::strerror(errno);
        }
        if (status == 0) { // make the rename itself durable
            fs::path dir = final_.parent_path();
            if (dir.empty()) dir = ".";
            const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
            if (dfd >= 0) {
                ::fsync(dfd);
                ::close(dfd);
            }
        }
    }
    MPI_Bcast(&status, 1, MPI_INT, 0, comm_); // nobody returns before the rename is done
    committed_ = true;
    if (status == 1) fail("closing the file failed; the previous result is unchanged");
    if (status == 2) fail("fsync of the tmp file failed: " + err);
    if (status == 3) fail("renaming the tmp file onto the result failed: " + err);
}

H5File::~H5File() {
    if (moved_from_) return;
    const bool had_file = static_cast<bool>(file_) || released_;
    file_.reset();
    if (writable_ && !committed_ && had_file) {
        MPI_Barrier(comm_); // every rank has closed before the tmp goes
        if (rank_ == 0) {
            std::error_code ec;
            fs::remove(open_path_, ec);
        }
        MPI_Barrier(comm_); // and no rank goes on before it has gone
    }
}

void H5File::require_writable(const char* what) const {
    if (moved_from_ || (!file_ && !released_))
        throw std::logic_error(fmt::format("H5File::{}: file is closed", what));
    if (!writable_)
        throw std::logic_error(
            fmt::format("H5File::{}: '{}' is open read-only", what, final_.string()));
}

void H5File::fail(const std::string& what) const {
    throw RunFailure(fmt::format("{}: {}", final_.string(), what));
}

// ---------------------------------------------------------------------------------------------
// groups and attributes

Hid H5File::open_or_create_group(const std::string& group) {
    if (group.empty() || group == "/") return Hid(H5Oopen(fid(), "/", H5P_DEFAULT), H5Oclose);
    if (exists(group)) {
        Hid o(H5Oopen(fid(), group.c_str(), H5P_DEFAULT), H5Oclose);
        if (!o) fail("cannot open '" + group + "'");
        return o;
    }
    Hid lcpl = plist(H5P_LINK_CREATE);
    H5Pset_create_intermediate_group(lcpl.get(), 1);
    Hid g(H5Gcreate2(fid(), group.c_str(), lcpl.get(), H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
    if (!g) fail("cannot create group '" + group + "'");
    return g;
}

Hid H5File::open_object(const std::string& path) const {
    if (!exists(path)) throw InputError(final_.string(), path, "missing in the file");
    Hid o(H5Oopen(fid(), path.c_str(), H5P_DEFAULT), H5Oclose);
    if (!o) fail("cannot open '" + path + "'");
    return o;
}

namespace {
/// Writes (replacing) a scalar or string attribute on `obj`.
void put_attr(hid_t obj, const std::string& name, hid_t file_type, hid_t mem_type,
              const void* value, const std::string& where) {
    if (H5Aexists(obj, name.c_str()) > 0) H5Adelete(obj, name.c_str());
    Hid space(H5Screate(H5S_SCALAR), H5Sclose);
    Hid a(H5Acreate2(obj, name.c_str(), file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT),
          H5Aclose);
    if (!a || H5Awrite(a.get(), mem_type, value) < 0)
        throw RunFailure(fmt::format("{}: cannot write attribute '{}'", where, name));
}
void put_string_attr(hid_t obj, const std::string& name, const std::string& v,
                     const std::string& where) {
    Hid t = string_type(v.size());
    std::string buf = v;
    buf.resize(std::max<std::size_t>(v.size(), 1), '\0');
    put_attr(obj, name, t.get(), t.get(), buf.data(), where);
}
} // namespace

void H5File::attr(const std::string& group, const std::string& name, double v,
                  const std::string& units) {
    require_writable("attr");
    Hid g = open_or_create_group(group);
    put_attr(g.get(), name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &v, final_.string());
    if (!units.empty()) put_string_attr(g.get(), name + "_units", units, final_.string());
}

void H5File::attr(const std::string& group, const std::string& name, std::int64_t v) {
    require_writable("attr");
    Hid g = open_or_create_group(group);
    put_attr(g.get(), name, H5T_STD_I64LE, H5T_NATIVE_INT64, &v, final_.string());
}

void H5File::attr(const std::string& group, const std::string& name, const std::string& v) {
    require_writable("attr");
    Hid g = open_or_create_group(group);
    put_string_attr(g.get(), name, v, final_.string());
}

// ---------------------------------------------------------------------------------------------
// writers

namespace {
/// Creates (replacing) a dataset with intermediate groups and its "units" attribute.
Hid create_dataset(hid_t file, const std::string& path, hid_t type, hid_t space, hid_t dcpl,
                   const std::string& units, const std::string& where) {
    if (H5Lexists(file, path.c_str(), H5P_DEFAULT) > 0) H5Ldelete(file, path.c_str(), H5P_DEFAULT);
    Hid lcpl = plist(H5P_LINK_CREATE);
    H5Pset_create_intermediate_group(lcpl.get(), 1);
    Hid d(H5Dcreate2(file, path.c_str(), type, space, lcpl.get(), dcpl, H5P_DEFAULT), H5Dclose);
    if (!d) throw RunFailure(fmt::format("{}: cannot create dataset '{}'", where, path));
    put_string_attr(d.get(), "units", units, where);
    return d;
}
} // namespace

template <class T>
void H5File::write_replicated(const std::string& path, std::span<const T> data,
                              std::vector<hsize_t> dims, const std::string& units) {
    require_writable("write");
    const hsize_t n = std::accumulate(dims.begin(), dims.end(), hsize_t{1}, std::multiplies<>());
    if (dims.empty() || n != data.size())
        throw std::invalid_argument(
            fmt::format("H5File::write '{}': {} values for shape of {}", path, data.size(), n));
    Hid space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose);
    Hid d = create_dataset(fid(), path, H5Traits<T>::file(), space.get(), H5P_DEFAULT, units,
                           final_.string());
    if (n == 0) return;
    Hid mem(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose);
    if (rank_ != 0) {
        H5Sselect_none(mem.get());
        H5Sselect_none(space.get());
    }
    Hid xfer = collective_xfer();
    const herr_t rc =
        H5Dwrite(d.get(), H5Traits<T>::mem(), mem.get(), space.get(), xfer.get(), data.data());
    if (!all_ok(comm_, rc >= 0)) fail("writing '" + path + "' failed");
}

void H5File::write(const std::string& path, std::span<const double> data, std::vector<hsize_t> dims,
                   const std::string& units) {
    write_replicated<double>(path, data, std::move(dims), units);
}
void H5File::write(const std::string& path, std::span<const std::int64_t> data,
                   std::vector<hsize_t> dims, const std::string& units) {
    write_replicated<std::int64_t>(path, data, std::move(dims), units);
}

void H5File::write_text(const std::string& path, const std::string& text) {
    require_writable("write_text");
    // every rank must agree on the length (the dataset's type); rank 0's text is written
    unsigned long long len = text.size();
    MPI_Bcast(&len, 1, MPI_UNSIGNED_LONG_LONG, 0, comm_);
    Hid type = string_type(static_cast<std::size_t>(len));
    Hid space(H5Screate(H5S_SCALAR), H5Sclose);
    Hid d = create_dataset(fid(), path, type.get(), space.get(), H5P_DEFAULT, "", final_.string());
    std::string buf = rank_ == 0 ? text : std::string();
    buf.resize(std::max<std::size_t>(static_cast<std::size_t>(len), 1), '\0');
    Hid mem(H5Screate(H5S_SCALAR), H5Sclose);
    if (rank_ != 0) {
        H5Sselect_none(mem.get());
        H5Sselect_none(space.get());
    }
    Hid xfer = collective_xfer();
    const herr_t rc = H5Dwrite(d.get(), type.get(), mem.get(), space.get(), xfer.get(), buf.data());
    if (!all_ok(comm_, rc >= 0)) fail("writing '" + path + "' failed");
}

std::string H5File::read_text(const std::string& path) const {
    Hid d(H5Dopen2(fid(), path.c_str(), H5P_DEFAULT), H5Dclose);
    if (!d) throw InputError(final_.string(), path, "missing in the file");
    Hid t(H5Dget_type(d.get()), H5Tclose);
    if (H5Tget_class(t.get()) != H5T_STRING || H5Tis_variable_str(t.get()) > 0)
        throw InputError(final_.string(), path, "not a fixed-length string dataset");
    std::string buf(H5Tget_size(t.get()), '\0');
    Hid xfer = collective_xfer();
    const herr_t rc = H5Dread(d.get(), t.get(), H5S_ALL, H5S_ALL, xfer.get(), buf.data());
    if (!all_ok(comm_, rc >= 0)) fail("reading '" + path + "' failed");
    buf.resize(std::strlen(buf.c_str()));
    return buf;
}

template <class T, class S>
bool H5File::write_rounds(hid_t d, hid_t space, const std::vector<hsize_t>& dims,
                          std::size_t row_axis, hsize_t frame, IdView ids, std::span<const S> rows,
                          int ncomp, std::int64_t n_total, const std::string& failure) {
    const std::int64_t round = write_round(ncomp, size_);
    Hid xfer = collective_xfer();
    bool ok = true;
    for (std::int64_t g0 = 0; g0 < n_total; g0 += round) {
        const std::int64_t len = std::min(round, n_total - g0);
        const std::vector<T>& block =
            redistribute<T>(comm_, size_, rank_, ids, rows, ncomp, g0, len, *scratch_, ok);
        if (!all_ok(comm_, ok)) return false;
        const IdBlock blk = id_block(len, size_, rank_);
        std::vector<hsize_t> start(dims.size(), 0), count = dims;
        if (row_axis == 1) { // one frame of a series
            start[0] = frame;
            count[0] = 1;
        }
        start[row_axis] = static_cast<hsize_t>(g0 + blk.begin);
        count[row_axis] = static_cast<hsize_t>(blk.end - blk.begin);
        const Hid mem = select_rows(space, start, count, row_axis);
        const herr_t rc =
            H5Dwrite(d, H5Traits<T>::mem(), mem.get(), space, xfer.get(), block.data());
        if (!all_ok(comm_, rc >= 0)) fail(failure);
    }
    return true;
}

template <class T, class S>
void H5File::write_rows(const std::string& path, IdView ids, std::span<const S> rows, int ncomp,
                        std::int64_t n_total, const std::string& units) {
    require_writable("write_by_id");
    bool ok = rows_valid(ids, rows.size(), ncomp, n_total);
    std::int64_t local = static_cast<std::int64_t>(ids.size());
    std::int64_t global = 0;
    MPI_Allreduce(&local, &global, 1, MPI_INT64_T, MPI_SUM, comm_);
    if (!all_ok(comm_, ok && global == n_total))
        throw std::invalid_argument(fmt::format(
            "H5File::write_by_id '{}': ids must be a permutation of 0..{} with {} values each "
            "({} rows given over all ranks)",
            path, n_total - 1, ncomp, global));
    const std::vector<hsize_t> dims = row_dims(n_total, ncomp);
    const int rank_n = static_cast<int>(dims.size());
    Hid space(H5Screate_simple(rank_n, dims.data(), nullptr), H5Sclose);
    Hid d = create_dataset(fid(), path, H5Traits<T>::file(), space.get(), H5P_DEFAULT, units,
                           final_.string());
    // In rounds of ids, each rank writing at most 48 KiB of rows a round (2,048 rows of 3
    // values): the redistribution's four buffers (ids and rows sent and received) hold a round,
    // not the whole dataset (a whole dataset's buffers are 7.1 MB on each of 2 ranks at
    // Lethabo's stop checkpoint; docs/performance.md §5). A round's rows are counted first, so that
    // its arrays are made once, not grown.
    if (!write_rounds<T>(d.get(), space.get(), dims, 0, 0, ids, rows, ncomp, n_total,
                         "writing '" + path + "' failed")) { // nothing of it stays in the file
        d = Hid();
        H5Ldelete(fid(), path.c_str(), H5P_DEFAULT);
        *scratch_ = RowScratch{};
        throw std::invalid_argument(
            fmt::format("H5File::write_by_id '{}': duplicate ids over the ranks", path));
    }
    // a one-off write (a checkpoint's or a result's per-ball fields) keeps no row buffers: only
    // trajectory frames (Series::append) reuse them
    *scratch_ = RowScratch{};
}

void H5File::write_by_id(const std::string& path, IdView ids, std::span<const double> rows,
                         int ncomp, std::int64_t n_total, const std::string& units) {
    write_rows<double, double>(path, ids, rows, ncomp, n_total, units);
}
void H5File::write_by_id(const std::string& path, IdView ids, std::span<const std::int64_t> rows,
                         int ncomp, std::int64_t n_total, const std::string& units) {
    write_rows<std::int64_t, std::int64_t>(path, ids, rows, ncomp, n_total, units);
}
void H5File::write_by_id(const std::string& path, IdView ids, std::span<const std::int32_t> rows,
                         int ncomp, std::int64_t n_total, const std::string& units) {
    write_rows<std::int64_t, std::int32_t>(path, ids, rows, ncomp, n_total, units);
}
void H5File::write_by_id(const std::string& path, IdView ids, std::span<const std::uint16_t> rows,
                         int ncomp, std::int64_t n_total, const std::string& units) {
    write_rows<std::int64_t, std::uint16_t>(path, ids, rows, ncomp, n_total, units);
}

template <class T>
std::int64_t H5File::write_cat(const std::string& path, std::span<const T> rows, int ncomp,
                               const std::string& units) {
    require_writable("write_concat");
    const bool ok = ncomp >= 1 && rows.size() % static_cast<std::size_t>(std::max(ncomp, 1)) == 0;
    if (!all_ok(comm_, ok))
        throw std::invalid_argument(
            fmt::format("H5File::write_concat '{}': {} values is not a multiple of ncomp {}", path,
                        rows.size(), ncomp));
    const auto mine = static_cast<std::int64_t>(rows.size()) / ncomp;
    std::int64_t before = 0, total = 0;
    MPI_Exscan(&mine, &before, 1, MPI_INT64_T, MPI_SUM, comm_);
    if (rank_ == 0) before = 0; // MPI_Exscan leaves rank 0's result undefined
    MPI_Allreduce(&mine, &total, 1, MPI_INT64_T, MPI_SUM, comm_);

    const std::vector<hsize_t> dims = row_dims(total, ncomp);
    const int nd = static_cast<int>(dims.size());
    Hid space(H5Screate_simple(nd, dims.data(), nullptr), H5Sclose);
    Hid d = create_dataset(fid(), path, H5Traits<T>::file(), space.get(), H5P_DEFAULT, units,
                           final_.string());
    if (total == 0) return 0;
    const std::array<hsize_t, 2> count{static_cast<hsize_t>(mine), static_cast<hsize_t>(ncomp)};
    Hid mem(H5Screate_simple(nd, count.data(), nullptr), H5Sclose);
    select_rows(space.get(), mem.get(), static_cast<hsize_t>(before), count[0], count[1]);
    Hid xfer = collective_xfer();
    const herr_t rc =
        H5Dwrite(d.get(), H5Traits<T>::mem(), mem.get(), space.get(), xfer.get(), rows.data());
    if (!all_ok(comm_, rc >= 0)) fail("writing '" + path + "' failed");
    return total;
}

template <class T>
void H5File::write_cat_blocks(const std::string& path, std::size_t rows, int ncomp,
                              std::size_t block_rows,
                              const std::function<void(std::size_t, std::span<T>)>& fill,
                              const std::string& units) {
    require_writable("write_concat_blocks");
    if (ncomp < 1 || block_rows < 1)
        throw std::invalid_argument(
            fmt::format("H5File::write_concat_blocks '{}': ncomp {} and block_rows {} must be >= 1",
                        path, ncomp, block_rows));
    const auto mine = static_cast<std::int64_t>(rows);
    std::int64_t before = 0, total = 0, blocks = 0;
    MPI_Exscan(&mine, &before, 1, MPI_INT64_T, MPI_SUM, comm_);
    if (rank_ == 0) before = 0; // MPI_Exscan leaves rank 0's result undefined
    MPI_Allreduce(&mine, &total, 1, MPI_INT64_T, MPI_SUM, comm_);
    const auto my_blocks = static_cast<std::int64_t>((rows + block_rows - 1) / block_rows);
    MPI_Allreduce(&my_blocks, &blocks, 1, MPI_INT64_T, MPI_MAX, comm_);

    const auto nc = static_cast<hsize_t>(ncomp);
    const std::vector<hsize_t> dims = row_dims(total, ncomp); // [total] for one value a row
    const int nd = static_cast<int>(dims.size());
    Hid space(H5Screate_simple(nd, dims.data(), nullptr), H5Sclose);
    Hid d = create_dataset(fid(), path, H5Traits<T>::file(), space.get(), H5P_DEFAULT, units,
                           final_.string());
    Hid xfer = collective_xfer();
    bool ok = true;
    std::vector<T> buf;
    for (std::int64_t b = 0; b < blocks; ++b) {
        const std::size_t first = static_cast<std::size_t>(b) * block_rows;
        const std::size_t n = first < rows ? std::min(block_rows, rows - first) : 0;
        buf.resize(n * nc);
        if (n > 0) fill(first, std::span<T>(buf));
        const std::array<hsize_t, 2> count{n, nc};
        Hid fs(H5Dget_space(d.get()), H5Sclose);
        Hid ms(H5Screate_simple(nd, count.data(), nullptr), H5Sclose);
        select_rows(fs.get(), ms.get(), static_cast<hsize_t>(before) + first, n, nc);
        ok = H5Dwrite(d.get(), H5Traits<T>::mem(), ms.get(), fs.get(), xfer.get(), buf.data()) >=
                 0 &&
             ok;
    }
    if (!all_ok(comm_, ok)) fail("writing '" + path + "' failed");
}

void H5File::write_concat_blocks(const std::string& path, std::size_t rows, int ncomp,
                                 std::size_t block_rows,
                                 const std::function<void(std::size_t, std::span<double>)>& fill,
                                 const std::string& units) {
    write_cat_blocks<double>(path, rows, ncomp, block_rows, fill, units);
}
void H5File::write_concat_blocks(
    const std::string& path, std::size_t rows, int ncomp, std::size_t block_rows,
    const std::function<void(std::size_t, std::span<std::int64_t>)>& fill,
    const std::string& units) {
    write_cat_blocks<std::int64_t>(path, rows, ncomp, block_rows, fill, units);
}

void H5File::write_rank_row_blocks(const std::string& path, std::size_t len, std::size_t block,
                                   const std::function<void(std::size_t, std::span<double>)>& fill,
                                   const std::string& units) {
    require_writable("write_rank_row_blocks");
    const auto mine = static_cast<std::int64_t>(len);
    std::int64_t lo = mine, hi = mine;
    MPI_Allreduce(&mine, &lo, 1, MPI_INT64_T, MPI_MIN, comm_);
    MPI_Allreduce(&mine, &hi, 1, MPI_INT64_T, MPI_MAX, comm_);
    if (lo != hi || block < 1)
        throw std::invalid_argument(fmt::format(
            "H5File::write_rank_row_blocks '{}': rows of {} to {} values over the ranks (they "
            "must be equal) or block {} < 1",
            path, lo, hi, block));
    const std::array<hsize_t, 2> dims{static_cast<hsize_t>(size_), static_cast<hsize_t>(len)};
    Hid space(H5Screate_simple(2, dims.data(), nullptr), H5Sclose);
    Hid d = create_dataset(fid(), path, H5T_IEEE_F64LE, space.get(), H5P_DEFAULT, units,
                           final_.string());
    Hid xfer = collective_xfer();
    bool ok = true;
    std::vector<double> buf;
    for (std::size_t first = 0; first < len; first += block) { // the same blocks on every rank
        const std::size_t n = std::min(block, len - first);
        buf.resize(n);
        fill(first, std::span<double>(buf));
        const auto [fs, ms] = row_part(d.get(), static_cast<hsize_t>(rank_), first, n);
        ok =
            H5Dwrite(d.get(), H5T_NATIVE_DOUBLE, ms.get(), fs.get(), xfer.get(), buf.data()) >= 0 &&
            ok;
    }
    if (!all_ok(comm_, ok)) fail("writing '" + path + "' failed");
}

std::int64_t H5File::write_concat(const std::string& path, std::span<const double> rows, int ncomp,
                                  const std::string& units) {
    return write_cat<double>(path, rows, ncomp, units);
}
std::int64_t H5File::write_concat(const std::string& path, std::span<const std::int64_t> rows,
                                  int ncomp, const std::string& units) {
    return write_cat<std::int64_t>(path, rows, ncomp, units);
}

// ---------------------------------------------------------------------------------------------
// series

H5File::Series H5File::series(const std::string& path, int ncomp, std::int64_t n_total,
                              const std::string& units) {
    require_writable("series");
    if (ncomp < 1 || n_total < 0)
        throw std::invalid_argument(
            fmt::format("H5File::series '{}': ncomp {} n_total {}", path, ncomp, n_total));
    std::vector<hsize_t> dims{0, static_cast<hsize_t>(n_total)};
    std::vector<hsize_t> maxd{H5S_UNLIMITED, static_cast<hsize_t>(n_total)};
    if (ncomp > 1) {
        dims.push_back(static_cast<hsize_t>(ncomp));
        maxd.push_back(static_cast<hsize_t>(ncomp));
    }
    std::string group = parent_of(path);
    std::string time_path = (group == "/" ? std::string{} : group) + "/time";
    if (exists(path)) { // continue the frames of a seeded file (create_atomic_from)
        const std::vector<hsize_t> have = this->dims(path);
        if (have.size() != dims.size() ||
            !std::equal(have.begin() + 1, have.end(), dims.begin() + 1) || !exists(time_path))
            fail(fmt::format("series '{}' exists with another frame shape", path));
        Series s(this, path, time_path, ncomp, n_total);
        s.frames_ = have[0];
        return s;
    }
    // One frame deep, at most ~1 MiB of rows per chunk.
    std::vector<hsize_t> chunk = maxd;
    chunk[0] = 1;
    const hsize_t max_rows =
        std::max<hsize_t>(1, (hsize_t{1} << 20) / (8u * static_cast<hsize_t>(ncomp)));
    chunk[1] = std::clamp<hsize_t>(static_cast<hsize_t>(n_total), 1, max_rows);
    Hid dcpl = plist(H5P_DATASET_CREATE);
    H5Pset_chunk(dcpl.get(), static_cast<int>(chunk.size()), chunk.data());
    H5Pset_fill_time(dcpl.get(), H5D_FILL_TIME_NEVER);
    Hid space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), maxd.data()), H5Sclose);
    create_dataset(fid(), path, H5T_IEEE_F64LE, space.get(), dcpl.get(), units, final_.string());

    if (!exists(time_path)) {
        hsize_t t0 = 0, tmax = H5S_UNLIMITED, tchunk = 1024;
        Hid tcpl = plist(H5P_DATASET_CREATE);
        H5Pset_chunk(tcpl.get(), 1, &tchunk);
        Hid tspace(H5Screate_simple(1, &t0, &tmax), H5Sclose);
        create_dataset(fid(), time_path, H5T_IEEE_F64LE, tspace.get(), tcpl.get(), "s",
                       final_.string());
    }
    return Series(this, path, time_path, ncomp, n_total);
}

void H5File::Series::truncate(hsize_t frames) {
    H5File& f = *file_;
    f.require_writable("Series::truncate");
    if (frames > frames_)
        throw std::invalid_argument(fmt::format("Series::truncate '{}': it holds {} frames, not {}",
                                                path_, frames_, frames));
    if (frames == frames_) return;
    Hid d(H5Dopen2(f.fid(), path_.c_str(), H5P_DEFAULT), H5Dclose);
    if (!d) f.fail("cannot open series '" + path_ + "'");
    std::vector<hsize_t> dims{frames, static_cast<hsize_t>(n_total_)};
    if (ncomp_ > 1) dims.push_back(static_cast<hsize_t>(ncomp_));
    if (H5Dset_extent(d.get(), dims.data()) < 0) f.fail("cannot shrink '" + path_ + "'");
    Hid t(H5Dopen2(f.fid(), time_path_.c_str(), H5P_DEFAULT), H5Dclose);
    if (!t) f.fail("cannot open '" + time_path_ + "'");
    hsize_t tn = 0;
    {
        Hid ts(H5Dget_space(t.get()), H5Sclose);
        H5Sget_simple_extent_dims(ts.get(), &tn, nullptr);
    }
    if (tn > frames && H5Dset_extent(t.get(), &frames) < 0)
        f.fail("cannot shrink '" + time_path_ + "'");
    frames_ = frames;
}

void H5File::Series::append(IdView ids, std::span<const double> rows, double time) {
    H5File& f = *file_;
    f.require_writable("Series::append");
    bool ok = rows_valid(ids, rows.size(), ncomp_, n_total_);
    std::int64_t local = static_cast<std::int64_t>(ids.size()), global = 0;
    MPI_Allreduce(&local, &global, 1, MPI_INT64_T, MPI_SUM, f.comm_);
    if (!all_ok(f.comm_, ok && global == n_total_))
        throw std::invalid_argument(fmt::format(
            "Series::append '{}': ids must be a permutation of 0..{} with {} values each", path_,
            n_total_ - 1, ncomp_));
    Hid d(H5Dopen2(f.fid(), path_.c_str(), H5P_DEFAULT), H5Dclose);
    if (!d) f.fail("cannot open series '" + path_ + "'");
    std::vector<hsize_t> dims{frames_ + 1, static_cast<hsize_t>(n_total_)};
    if (ncomp_ > 1) dims.push_back(static_cast<hsize_t>(ncomp_));
    if (H5Dset_extent(d.get(), dims.data()) < 0) f.fail("cannot extend '" + path_ + "'");
    Hid space(H5Dget_space(d.get()), H5Sclose);
    // in rounds of ids like write_by_id: the redistribution holds a round's rows, not a frame's
    if (!f.write_rounds<double>(d.get(), space.get(), dims, 1, frames_, ids, rows, ncomp_, n_total_,
                                "writing a frame of '" + path_ + "' failed")) {
        dims[0] = frames_; // the frame is taken back: the series stays as it was
        H5Dset_extent(d.get(), dims.data());
        throw std::invalid_argument(
            fmt::format("Series::append '{}': duplicate ids over the ranks", path_));
    }
    Hid xfer = collective_xfer();
    // The group's time axis: extended by the first series of the group to reach this frame.
    Hid t(H5Dopen2(f.fid(), time_path_.c_str(), H5P_DEFAULT), H5Dclose);
    if (!t) f.fail("cannot open '" + time_path_ + "'");
    hsize_t tn = 0;
    {
        Hid ts(H5Dget_space(t.get()), H5Sclose);
        H5Sget_simple_extent_dims(ts.get(), &tn, nullptr);
    }
    if (tn < frames_ + 1) {
        hsize_t new_n = frames_ + 1;
        if (H5Dset_extent(t.get(), &new_n) < 0) f.fail("cannot extend '" + time_path_ + "'");
    }
    Hid ts(H5Dget_space(t.get()), H5Sclose);
    hsize_t one = 1, at = frames_;
    Hid tmem(H5Screate_simple(1, &one, nullptr), H5Sclose);
    if (f.rank_ == 0) {
        H5Sselect_hyperslab(ts.get(), H5S_SELECT_SET, &at, nullptr, &one, nullptr);
    } else {
        H5Sselect_none(ts.get());
        H5Sselect_none(tmem.get());
    }
    const herr_t rc = H5Dwrite(t.get(), H5T_NATIVE_DOUBLE, tmem.get(), ts.get(), xfer.get(), &time);
    if (!all_ok(f.comm_, rc >= 0)) f.fail("writing '" + time_path_ + "' failed");
    ++frames_;
}

// ---------------------------------------------------------------------------------------------
// readers

bool H5File::exists(const std::string& path) const {
    if (path.empty() || path == "/") return true;
    // Check each component so that a missing intermediate group is "false", not an error.
    std::size_t pos = 0;
    while (true) {
        pos = path.find('/', pos + 1);
        const std::string prefix = path.substr(0, pos);
        if (!prefix.empty() && prefix != "/" && H5Lexists(fid(), prefix.c_str(), H5P_DEFAULT) <= 0)
            return false;
        if (pos == std::string::npos) return true;
    }
}

bool H5File::has_attr(const std::string& object, const std::string& name) const {
    if (!exists(object)) return false;
    Hid o = open_object(object);
    return H5Aexists(o.get(), name.c_str()) > 0;
}

std::vector<hsize_t> H5File::dims(const std::string& path) const {
    Hid o = open_object(path);
    Hid d(H5Dopen2(fid(), path.c_str(), H5P_DEFAULT), H5Dclose);
    if (!d) throw InputError(final_.string(), path, "is not a dataset");
    Hid s(H5Dget_space(d.get()), H5Sclose);
    const int nd = H5Sget_simple_extent_ndims(s.get());
    std::vector<hsize_t> out(static_cast<std::size_t>(std::max(nd, 0)));
    if (nd > 0) H5Sget_simple_extent_dims(s.get(), out.data(), nullptr);
    return out;
}

std::string H5File::units(const std::string& path) const {
    if (!has_attr(path, "units")) return {};
    return attr_string(path, "units");
}

template <class T> std::vector<T> H5File::read_all(const std::string& path) const {
    const std::vector<hsize_t> dd = dims(path);
    const hsize_t n = std::accumulate(dd.begin(), dd.end(), hsize_t{1}, std::multiplies<>());
    std::vector<T> out(n);
    if (n == 0) return out;
    Hid d(H5Dopen2(fid(), path.c_str(), H5P_DEFAULT), H5Dclose);
    Hid xfer = collective_xfer();
    const herr_t rc =
        H5Dread(d.get(), H5Traits<T>::mem(), H5S_ALL, H5S_ALL, xfer.get(), out.data());
    if (!all_ok(comm_, rc >= 0)) fail("reading '" + path + "' failed");
    return out;
}

template <class T>
void H5File::read_range(const std::string& path, hsize_t begin, hsize_t rows, hsize_t ncomp,
                        std::vector<T>& out) const {
    const std::vector<hsize_t> dd = dims(path);
    if (dd.size() != 2 || dd[1] != ncomp || begin + rows > dd[0])
        throw InputError(final_.string(), path,
                         fmt::format("expected [N, {}] with N >= {}", ncomp, begin + rows));
    out.resize(static_cast<std::size_t>(rows * ncomp));
    Hid d(H5Dopen2(fid(), path.c_str(), H5P_DEFAULT), H5Dclose);
    Hid space(H5Dget_space(d.get()), H5Sclose);
    const std::array<hsize_t, 2> count{rows, ncomp};
    Hid mem(H5Screate_simple(2, count.data(), nullptr), H5Sclose);
    select_rows(space.get(), mem.get(), begin, rows, ncomp);
    Hid xfer = collective_xfer();
    const herr_t rc =
        H5Dread(d.get(), H5Traits<T>::mem(), mem.get(), space.get(), xfer.get(), out.data());
    if (!all_ok(comm_, rc >= 0)) throw InputError(final_.string(), path, "cannot be read");
}

void H5File::read_row_range(const std::string& path, hsize_t begin, hsize_t rows, hsize_t ncomp,
                            std::vector<double>& out) const {
    read_range<double>(path, begin, rows, ncomp, out);
}
void H5File::read_row_range(const std::string& path, hsize_t begin, hsize_t rows, hsize_t ncomp,
                            std::vector<std::int64_t>& out) const {
    read_range<std::int64_t>(path, begin, rows, ncomp, out);
}

void H5File::read_row_blocks(
    const std::string& path, hsize_t row, std::size_t block,
    const std::function<void(std::size_t, std::span<const double>)>& use) const {
    const std::vector<hsize_t> dd = dims(path);
    if (!all_ok(comm_, dd.size() == 2 && row < dd[0] && block >= 1))
        throw InputError(final_.string(), path,
                         fmt::format("expected [N, len] with N > {} (block {})", row, block));
    const auto len = static_cast<std::size_t>(dd[1]);
    Hid d(H5Dopen2(fid(), path.c_str(), H5P_DEFAULT), H5Dclose);
    Hid xfer = collective_xfer();
    std::vector<double> buf;
    bool ok = static_cast<bool>(d);
    for (std::size_t first = 0; first < len; first += block) { // the same blocks on every rank
        const std::size_t n = std::min(block, len - first);
        buf.resize(n);
        const auto [fs, ms] = row_part(d.get(), row, first, n);
        ok = H5Dread(d.get(), H5T_NATIVE_DOUBLE, ms.get(), fs.get(), xfer.get(), buf.data()) >= 0 &&
             ok;
        if (!all_ok(comm_, ok)) throw InputError(final_.string(), path, "cannot be read");
        use(first, std::span<const double>(buf));
    }
}

std::vector<double> H5File::read_double(const std::string& path) const {
    return read_all<double>(path);
}
std::vector<std::int64_t> H5File::read_int64(const std::string& path) const {
    return read_all<std::int64_t>(path);
}

template <class T>
void H5File::read_rows(const std::string& path, std::span<const GlobalId> ids,
                       const std::function<std::span<T>(std::size_t)>& target) const {
    const std::vector<hsize_t> dd = dims(path);
    if (dd.empty() || dd.size() > 2)
        throw InputError(final_.string(), path, "expected a [N] or [N, ncomp] dataset");
    const auto n_total = static_cast<std::int64_t>(dd[0]);
    const int ncomp = dd.size() == 2 ? static_cast<int>(dd[1]) : 1;
    const std::size_t nc = static_cast<std::size_t>(ncomp);
    const bool ok =
        std::all_of(ids.begin(), ids.end(), [&](GlobalId id) { return id >= 0 && id < n_total; });
    if (!all_ok(comm_, ok))
        throw InputError(final_.string(), path,
                         fmt::format("an id asked for is outside [0, {})", n_total));

    const std::span<T> out = target(nc);
    if (!all_ok(comm_, out.size() == ids.size() * nc))
        throw InputError(final_.string(), path,
                         fmt::format("rows of {} values: not the rows the reader expects", nc));
    // 1. my block, one collective read
    const IdBlock blk = id_block(n_total, size_, rank_);
    const std::array<hsize_t, 2> start{static_cast<hsize_t>(blk.begin), 0};
    const std::array<hsize_t, 2> count{static_cast<hsize_t>(blk.end - blk.begin),
                                       static_cast<hsize_t>(ncomp)};
    std::vector<T> block(count[0] * nc);
    {
        Hid d(H5Dopen2(fid(), path.c_str(), H5P_DEFAULT), H5Dclose);
        Hid space(H5Dget_space(d.get()), H5Sclose);
        Hid mem(H5Screate_simple(static_cast<int>(dd.size()), count.data(), nullptr), H5Sclose);
        if (count[0] == 0) {
            H5Sselect_none(space.get());
            H5Sselect_none(mem.get());
        } else {
            H5Sselect_hyperslab(space.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(),
                                nullptr);
        }
        Hid xfer = collective_xfer();
        herr_t rc = 0;
        if (n_total > 0)
            rc = H5Dread(d.get(), H5Traits<T>::mem(), mem.get(), space.get(), xfer.get(),
                         block.data());
        if (!all_ok(comm_, rc >= 0)) fail("reading '" + path + "' failed");
    }
    if (size_ == 1) { // the block is the whole dataset: each row straight to its place
        for (std::size_t i = 0; i < ids.size(); ++i)
            std::copy_n(block.begin() +
                            static_cast<std::ptrdiff_t>(ids[i]) * static_cast<std::ptrdiff_t>(nc),
                        nc, out.begin() + static_cast<std::ptrdiff_t>(i * nc));
        return;
    }
    // 2. requests to the block owners, 3. rows back
    const auto P = static_cast<std::size_t>(size_);
    std::vector<int> req_n(P, 0), owner(ids.size());
    for (std::size_t i = 0; i < ids.size(); ++i) {
        owner[i] = id_owner(ids[i], n_total, size_);
        ++req_n[static_cast<std::size_t>(owner[i])];
    }
    std::vector<int> in_n(P, 0);
    MPI_Alltoall(req_n.data(), 1, MPI_INT, in_n.data(), 1, MPI_INT, comm_);
    std::vector<int> req_off(P, 0), in_off(P, 0);
    std::exclusive_scan(req_n.begin(), req_n.end(), req_off.begin(), 0);
    std::exclusive_scan(in_n.begin(), in_n.end(), in_off.begin(), 0);
    std::vector<GlobalId> req(ids.size());
    std::vector<std::size_t> slot(ids.size()); // where request i sits in the send buffer
    {
        std::vector<int> pos = req_off;
        for (std::size_t i = 0; i < ids.size(); ++i) {
            slot[i] = static_cast<std::size_t>(pos[static_cast<std::size_t>(owner[i])]++);
            req[slot[i]] = ids[i];
        }
    }
    const auto n_in = static_cast<std::size_t>(std::accumulate(in_n.begin(), in_n.end(), 0));
    std::vector<GlobalId> in(n_in);
    MPI_Alltoallv(req.data(), req_n.data(), req_off.data(), MPI_INT64_T, in.data(), in_n.data(),
                  in_off.data(), MPI_INT64_T, comm_);
    std::vector<T> reply(n_in * nc);
    for (std::size_t i = 0; i < n_in; ++i) {
        const auto k = static_cast<std::size_t>(in[i] - blk.begin);
        std::copy_n(block.begin() + static_cast<std::ptrdiff_t>(k * nc), nc,
                    reply.begin() + static_cast<std::ptrdiff_t>(i * nc));
    }
    std::vector<T>().swap(block); // what was asked for is in the reply
    std::vector<GlobalId>().swap(in);
    std::vector<GlobalId>().swap(req);
    for (auto* v : {&req_n, &req_off, &in_n, &in_off})
        for (int& x : *v) x *= ncomp;
    std::vector<T> got(ids.size() * nc);
    MPI_Alltoallv(reply.data(), in_n.data(), in_off.data(), H5Traits<T>::mpi(), got.data(),
                  req_n.data(), req_off.data(), H5Traits<T>::mpi(), comm_);
    std::vector<T>().swap(reply);
    for (std::size_t i = 0; i < ids.size(); ++i)
        std::copy_n(got.begin() + static_cast<std::ptrdiff_t>(slot[i] * nc), nc,
                    out.begin() + static_cast<std::ptrdiff_t>(i * nc));
}

std::vector<double> H5File::read_by_id(const std::string& path,
                                       std::span<const GlobalId> ids) const {
    std::vector<double> v;
    read_rows<double>(path, ids, [&](std::size_t nc) {
        v.resize(ids.size() * nc);
        return std::span<double>(v);
    });
    return v;
}
std::vector<std::int64_t> H5File::read_int64_by_id(const std::string& path,
                                                   std::span<const GlobalId> ids) const {
    std::vector<std::int64_t> v;
    read_rows<std::int64_t>(path, ids, [&](std::size_t nc) {
        v.resize(ids.size() * nc);
        return std::span<std::int64_t>(v);
    });
    return v;
}
void H5File::read_by_id(const std::string& path, std::span<const GlobalId> ids,
                        std::span<double> out) const {
    read_rows<double>(path, ids, [&](std::size_t) { return out; });
}
void H5File::read_by_id(const std::string& path, std::span<const GlobalId> ids,
                        std::span<std::int64_t> out) const {
    read_rows<std::int64_t>(path, ids, [&](std::size_t) { return out; });
}

namespace {
Hid open_attr(hid_t obj, const std::string& name, const std::string& file,
              const std::string& object) {
    if (H5Aexists(obj, name.c_str()) <= 0)
        throw InputError(file, object + "@" + name, "attribute missing in the file");
    return Hid(H5Aopen(obj, name.c_str(), H5P_DEFAULT), H5Aclose);
}
} // namespace

double H5File::attr_double(const std::string& object, const std::string& name) const {
    Hid o = open_object(object);
    Hid a = open_attr(o.get(), name, final_.string(), object);
    double v = 0;
    if (H5Aread(a.get(), H5T_NATIVE_DOUBLE, &v) < 0)
        throw InputError(final_.string(), object + "@" + name, "not a number");
    return v;
}

std::int64_t H5File::attr_int64(const std::string& object, const std::string& name) const {
    Hid o = open_object(object);
    Hid a = open_attr(o.get(), name, final_.string(), object);
    Hid t(H5Aget_type(a.get()), H5Tclose);
    if (H5Tget_class(t.get()) != H5T_INTEGER)
        throw InputError(final_.string(), object + "@" + name, "not an integer");
    std::int64_t v = 0;
    if (H5Aread(a.get(), H5T_NATIVE_INT64, &v) < 0)
        throw InputError(final_.string(), object + "@" + name, "not an integer");
    return v;
}

std::string H5File::attr_string(const std::string& object, const std::string& name) const {
    Hid o = open_object(object);
    Hid a = open_attr(o.get(), name, final_.string(), object);
    Hid t(H5Aget_type(a.get()), H5Tclose);
    if (H5Tget_class(t.get()) != H5T_STRING)
        throw InputError(final_.string(), object + "@" + name, "not a string");
    if (H5Tis_variable_str(t.get()) > 0) {
        char* p = nullptr;
        Hid mt(H5Tcopy(H5T_C_S1), H5Tclose);
        H5Tset_size(mt.get(), H5T_VARIABLE);
        if (H5Aread(a.get(), mt.get(), &p) < 0 || p == nullptr)
            throw InputError(final_.string(), object + "@" + name, "unreadable string");
        std::string s(p);
        H5free_memory(p);
        return s;
    }
    const std::size_t len = H5Tget_size(t.get());
    std::string s(len, '\0');
    if (H5Aread(a.get(), t.get(), s.data()) < 0)
        throw InputError(final_.string(), object + "@" + name, "unreadable string");
    s.erase(std::find(s.begin(), s.end(), '\0'), s.end());
    return s;
}

} // namespace mw::output

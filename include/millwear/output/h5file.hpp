#pragma once
/// \file
/// Parallel HDF5 result and checkpoint files (docs/output.md).
///
/// Every call on an H5File is collective over the file's communicator: all ranks call the same
/// member functions in the same order with the same path/name/shape arguments (HDF5 metadata
/// operations are collective in the mpio driver). Data arguments differ only where a function says
/// so (write_by_id, Series::append, read_by_id).
///
/// Atomicity: create_atomic() writes to `final_path + ".tmp"`; commit() flushes, closes, fsyncs and
/// renames the tmp file onto the final path (rename(2) is atomic on POSIX), so a run killed at any
/// moment leaves the previous complete result readable. Without commit() the destructor removes the
/// tmp file.
///
/// Units: every dataset carries a string attribute "units" (SI, e.g. "m", "m/s", "J"; "" for
/// counts and ids).
#include "millwear/core/types.hpp"

#include <hdf5.h>
#include <mpi.h>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace mw::output {

/// Owner of one HDF5 identifier; closes it with the matching H5?close on destruction.
class Hid {
public:
    using Closer = herr_t (*)(hid_t);
    Hid() = default;
    Hid(hid_t id, Closer closer) noexcept
        : id_(id)
        , close_(closer) {}
    Hid(const Hid&) = delete;
    Hid& operator=(const Hid&) = delete;
    Hid(Hid&& o) noexcept
        : id_(o.id_)
        , close_(o.close_) {
        o.id_ = H5I_INVALID_HID;
    }
    Hid& operator=(Hid&& o) noexcept {
        if (this != &o) {
            reset();
            id_ = o.id_;
            close_ = o.close_;
            o.id_ = H5I_INVALID_HID;
        }
        return *this;
    }
    ~Hid() { reset(); }
    /// Closes now; returns the close status (0 when there was nothing to close).
    herr_t reset() noexcept {
        herr_t rc = 0;
        if (id_ >= 0 && close_ != nullptr) rc = close_(id_);
        id_ = H5I_INVALID_HID;
        return rc;
    }
    hid_t get() const noexcept { return id_; }
    explicit operator bool() const noexcept { return id_ >= 0; }

private:
    hid_t id_ = H5I_INVALID_HID;
    Closer close_ = nullptr;
};

/// Contiguous block of ids [begin, end) that rank `rank` of `size` handles for `n_total` rows:
/// the first n_total % size ranks get one row more.
struct IdBlock {
    std::int64_t begin = 0;
    std::int64_t end = 0;
};
IdBlock id_block(std::int64_t n_total, int size, int rank) noexcept;
/// The rank whose id_block() holds `id` (0 <= id < n_total).
int id_owner(std::int64_t id, std::int64_t n_total, int size) noexcept;

struct RowScratch; ///< reusable buffers of the by-id redistribution (h5file.cpp)

/// The ids of a rank's rows as its caller holds them: 64-bit (GlobalId) or 32-bit (StoreId, a
/// particle store's, so that the writers need no 64-bit copy of them). A view: the ids must
/// outlive it.
class IdView {
public:
    IdView(std::span<const GlobalId> ids) noexcept
        : wide_(ids.data())
        , n_(ids.size()) {}
    IdView(std::span<const StoreId> ids) noexcept
        : narrow_(ids.data())
        , n_(ids.size()) {}
    IdView(const std::vector<GlobalId>& ids) noexcept
        : IdView(std::span<const GlobalId>(ids)) {}
    IdView(const std::vector<StoreId>& ids) noexcept
        : IdView(std::span<const StoreId>(ids)) {}
    GlobalId operator[](std::size_t i) const noexcept {
        return wide_ != nullptr ? wide_[i] : static_cast<GlobalId>(narrow_[i]);
    }
    std::size_t size() const noexcept { return n_; }

private:
    const GlobalId* wide_ = nullptr;
    const StoreId* narrow_ = nullptr;
    std::size_t n_ = 0;
};

class H5File {
public:
    /// Collective. Creates `final_path` + ".tmp" (truncating); nothing at final_path changes until
    /// commit(). Throws mw::InputError(final_path, "output.file", ...) if the file cannot be
    /// created.
    static H5File create_atomic(MPI_Comm comm, const std::filesystem::path& final_path);
    /// Collective. Opens an existing file read-only; mw::InputError(file, "", ...) if it is missing
    /// or not an HDF5 file.
    static H5File open_read(MPI_Comm comm, const std::filesystem::path& path);
    /// Collective. Like create_atomic(), but the tmp file starts as a byte copy of the HDF5 file
    /// `seed` (opened read-write): a resumed run continues the trajectory frames its checkpoint
    /// kept (docs/robustness.md). mw::InputError(seed, "--resume", ...) if `seed` is missing or
    /// not HDF5.
    static H5File create_atomic_from(MPI_Comm comm, const std::filesystem::path& final_path,
                                     const std::filesystem::path& seed);
    /// Collective. Copies the bytes of `src` to `dst` atomically (dst + ".tmp", fsync, rename):
    /// `dst` is always either its previous content or a complete copy. Call flush() on an open
    /// writable `src` first. mw::RunFailure on every rank if the copy fails.
    static void copy_atomic(MPI_Comm comm, const std::filesystem::path& src,
                            const std::filesystem::path& dst);

    H5File(H5File&&) noexcept;
    H5File& operator=(H5File&&) = delete;
    H5File(const H5File&) = delete;
    H5File& operator=(const H5File&) = delete;
    /// Collective. Without commit(): closes and removes the .tmp, leaving any previous final file.
    ~H5File();

    /// Collective: flushes and closes, then rank 0 fsyncs and renames tmp -> final, barrier.
    /// Throws mw::RunFailure on every rank if any step failed.
    void commit();

    /// Collective: flushes everything written so far to the file on disk (H5Fflush, global), so
    /// that a byte copy of open_path() is a consistent HDF5 file.
    void flush();

    /// Collective: closes the file until the next call that uses it, which opens it again
    /// (read-write, the same driver). A run releases its result file once its datasets are made
    /// and before each checkpoint, so that the HDF5 metadata cache and the MPI-IO state of a file
    /// it is not writing are not held through the steps, and a checkpoint opens one file, not
    /// two (docs/performance.md §5, "Files"). Nothing written is lost: closing
    /// writes it all out. A no-op on a released file.
    void release();
    /// Whether the file is closed by release() (and opened again by its next use).
    bool released() const noexcept { return released_; }

    /// The final path (where the committed file lives).
    const std::filesystem::path& path() const noexcept { return final_; }
    /// The file actually open: the tmp path while writing, the final path when reading.
    const std::filesystem::path& open_path() const noexcept { return open_path_; }
    MPI_Comm comm() const noexcept { return comm_; }
    bool writable() const noexcept { return writable_; }

    // ---- attributes on a group (created on demand); same value on all ranks ----
    void attr(const std::string& group, const std::string& name, double v,
              const std::string& units = "");
    void attr(const std::string& group, const std::string& name, std::int64_t v);
    void attr(const std::string& group, const std::string& name, const std::string& v);
    void attr(const std::string& group, const std::string& name, const char* v) {
        attr(group, name, std::string(v));
    }

    // ---- replicated datasets: every rank holds the same data; rank 0's is written ----
    /// `dims` gives the shape; its product must equal data.size(). Replaces an existing dataset.
    void write(const std::string& path, std::span<const double> data, std::vector<hsize_t> dims,
               const std::string& units);
    void write(const std::string& path, std::span<const std::int64_t> data,
               std::vector<hsize_t> dims, const std::string& units = "");

    /// A text (rank 0's) as a scalar fixed-length UTF-8 string dataset (h5py: f[path][()] gives
    /// bytes). Replaces an existing dataset. read_text() reads it back on every rank.
    void write_text(const std::string& path, const std::string& text);
    std::string read_text(const std::string& path) const;

    // ---- distributed rows ordered by id ----
    /// Rows distributed over ranks, written so that row k of the dataset is the row whose id is k.
    /// The ids over all ranks must be a permutation of 0..n_total-1 (checked; std::invalid_argument
    /// on every rank otherwise). Shape [n_total] for ncomp == 1, else [n_total, ncomp].
    /// Redistributes rows to contiguous id blocks (MPI_Alltoallv), then one collective hyperslab
    /// write.
    void write_by_id(const std::string& path, IdView ids, std::span<const double> rows, int ncomp,
                     std::int64_t n_total, const std::string& units);
    void write_by_id(const std::string& path, IdView ids, std::span<const std::int64_t> rows,
                     int ncomp, std::int64_t n_total, const std::string& units = "");
    /// Narrower integers (a store's 32-bit ids, 16-bit material indices), written as 64-bit
    /// integers like the overload above: widened a round at a time, with no 64-bit copy of the
    /// whole field (8 B a ball at the peak of a stop checkpoint, docs/performance.md §5).
    void write_by_id(const std::string& path, IdView ids, std::span<const std::int32_t> rows,
                     int ncomp, std::int64_t n_total, const std::string& units = "");
    void write_by_id(const std::string& path, IdView ids, std::span<const std::uint16_t> rows,
                     int ncomp, std::int64_t n_total, const std::string& units = "");

    /// Rows in no id order, e.g. contact history entries for a checkpoint: the rows of rank 0,
    /// then rank 1, ... concatenated into [sum of rows] (ncomp == 1) or [sum, ncomp], with one
    /// collective hyperslab write. Returns the total number of rows. Read back with read_double /
    /// read_int64 (the order depends on the decomposition; key the rows by a column of ids).
    std::int64_t write_concat(const std::string& path, std::span<const double> rows, int ncomp,
                              const std::string& units);
    std::int64_t write_concat(const std::string& path, std::span<const std::int64_t> rows,
                              int ncomp, const std::string& units = "");
    /// write_concat without an array of all rows: this rank's `rows` rows are produced
    /// `block_rows` at a time by `fill(first, out)` (rows [first, first + out.size() / ncomp)
    /// into `out`); shape [sum of rows, ncomp] ([sum of rows] for ncomp == 1, as write_concat).
    /// Every rank makes the same number of collective
    /// writes (empty ones when it has no more rows).
    void write_concat_blocks(const std::string& path, std::size_t rows, int ncomp,
                             std::size_t block_rows,
                             const std::function<void(std::size_t, std::span<double>)>& fill,
                             const std::string& units);
    void write_concat_blocks(const std::string& path, std::size_t rows, int ncomp,
                             std::size_t block_rows,
                             const std::function<void(std::size_t, std::span<std::int64_t>)>& fill,
                             const std::string& units = "");

    /// One row per rank, [ranks, len] (row r is rank r's; every rank gives the same len, else
    /// std::invalid_argument on every rank), without an array of the whole row: this rank's
    /// values are produced `block` at a time by `fill(first, out)` (values [first, first +
    /// out.size()) into `out`). Read a row back with read_row_range(path, r, 1, len, out).
    void write_rank_row_blocks(const std::string& path, std::size_t len, std::size_t block,
                               const std::function<void(std::size_t, std::span<double>)>& fill,
                               const std::string& units);

    /// Appendable frames [T, n_total, ncomp] ([T, n_total] for ncomp == 1), chunked one frame
    /// deep, rows written by id as in write_by_id, with a [T] dataset "time" (units "s") in the
    /// same group shared by every series of that group.
    class Series {
    public:
        /// Collective: appends one frame at simulated time `time` (s).
        void append(IdView ids, std::span<const double> rows, double time);
        /// Frames written so far.
        hsize_t frames() const noexcept { return frames_; }
        /// Collective: drops the frames from `frames` on (this dataset and the group's time axis
        /// shrink to `frames` rows); the next append() writes frame `frames`. Nothing happens when
        /// it holds no more than that. std::invalid_argument if it holds fewer.
        void truncate(hsize_t frames);

    private:
        friend class H5File;
        Series(H5File* f, std::string path, std::string time_path, int ncomp, std::int64_t n)
            : file_(f)
            , path_(std::move(path))
            , time_path_(std::move(time_path))
            , ncomp_(ncomp)
            , n_total_(n) {}
        H5File* file_;
        std::string path_;
        std::string time_path_;
        int ncomp_;
        std::int64_t n_total_;
        hsize_t frames_ = 0;
    };
    /// Collective: creates the (empty) series dataset at `path` and, if absent, its group's "time".
    /// If the dataset exists already (a file from create_atomic_from()) with the same frame shape,
    /// the Series continues it: frames() is its current length. The Series refers to this
    /// H5File, which must outlive it and stay where it is (not moved).
    Series series(const std::string& path, int ncomp, std::int64_t n_total,
                  const std::string& units);

    // ---- readers (collective) ----
    bool exists(const std::string& path) const;
    bool has_attr(const std::string& object, const std::string& name) const;
    /// Shape of a dataset; mw::InputError(file, path, ...) if it is missing.
    std::vector<hsize_t> dims(const std::string& path) const;
    /// The "units" attribute of a dataset ("" if it has none).
    std::string units(const std::string& path) const;
    /// A whole dataset, on every rank (row-major).
    std::vector<double> read_double(const std::string& path) const;
    std::vector<std::int64_t> read_int64(const std::string& path) const;
    /// Rows [begin, begin + rows) of the [N, ncomp] dataset `path` into `out` (resized to
    /// rows * ncomp; its capacity is reused). The row ranges may differ between ranks. Throws
    /// mw::InputError naming the file and dataset if the shape does not hold the rows.
    void read_row_range(const std::string& path, hsize_t begin, hsize_t rows, hsize_t ncomp,
                        std::vector<double>& out) const;
    void read_row_range(const std::string& path, hsize_t begin, hsize_t rows, hsize_t ncomp,
                        std::vector<std::int64_t>& out) const;
    /// Row `row` of the [N, len] double dataset `path` (the row may differ between ranks, len
    /// must not), `block` values at a time: `use(first, values)` gets values [first, first +
    /// values.size()). No array of the whole row (write_rank_row_blocks' reader). Throws
    /// mw::InputError naming the file and dataset if the shape does not hold the row.
    void
    read_row_blocks(const std::string& path, hsize_t row, std::size_t block,
                    const std::function<void(std::size_t, std::span<const double>)>& use) const;
    /// Rows of a [N] or [N, ncomp] dataset for the ids this rank asks for, in the order asked
    /// (ids.size() * ncomp values). Each rank reads its contiguous id block with one collective
    /// hyperslab read and the rows travel to the ranks that asked (MPI_Alltoallv).
    std::vector<double> read_by_id(const std::string& path, std::span<const GlobalId> ids) const;
    std::vector<std::int64_t> read_int64_by_id(const std::string& path,
                                               std::span<const GlobalId> ids) const;
    /// The same rows into `out` (ids.size() * ncomp values, e.g. a field of a particle store):
    /// no copy of them is returned, and on one rank each row goes from the block read straight to
    /// its place (no request or reply buffers). Throws mw::InputError if the dataset's rows do not
    /// have out.size() / ids.size() components.
    void read_by_id(const std::string& path, std::span<const GlobalId> ids,
                    std::span<double> out) const;
    void read_by_id(const std::string& path, std::span<const GlobalId> ids,
                    std::span<std::int64_t> out) const;
    double attr_double(const std::string& object, const std::string& name) const;
    std::int64_t attr_int64(const std::string& object, const std::string& name) const;
    std::string attr_string(const std::string& object, const std::string& name) const;

    /// The raw file handle, for what this class does not cover (collective rules apply).
    hid_t handle() const { return fid(); }

private:
    H5File(MPI_Comm comm, std::filesystem::path final_path, std::filesystem::path open_path,
           Hid file, bool writable);
    template <class T>
    void write_replicated(const std::string& path, std::span<const T> data,
                          std::vector<hsize_t> dims, const std::string& units);
    /// write_by_id(): rows of S written as T (the file's and the redistribution's type)
    template <class T, class S>
    void write_rows(const std::string& path, IdView ids, std::span<const S> rows, int ncomp,
                    std::int64_t n_total, const std::string& units);
    /// The rows by id into dataset `d` (file space `space` of shape `dims`) in rounds of ids
    /// (write_round): the id axis is `row_axis`, 0 for a dataset of rows, 1 for frame `frame` of
    /// a series. Returns false, the round not written, when the ranks' ids repeat; fail(failure)
    /// when a write fails.
    template <class T, class S>
    bool write_rounds(hid_t d, hid_t space, const std::vector<hsize_t>& dims, std::size_t row_axis,
                      hsize_t frame, IdView ids, std::span<const S> rows, int ncomp,
                      std::int64_t n_total, const std::string& failure);
    template <class T>
    std::int64_t write_cat(const std::string& path, std::span<const T> rows, int ncomp,
                           const std::string& units);
    template <class T> std::vector<T> read_all(const std::string& path) const;
    template <class T>
    void write_cat_blocks(const std::string& path, std::size_t rows, int ncomp,
                          std::size_t block_rows,
                          const std::function<void(std::size_t, std::span<T>)>& fill,
                          const std::string& units);
    template <class T>
    void read_range(const std::string& path, hsize_t begin, hsize_t rows, hsize_t ncomp,
                    std::vector<T>& out) const;
    template <class T>
    /// target(ncomp) gives the span the rows go to (ids.size() * ncomp values).
    void read_rows(const std::string& path, std::span<const GlobalId> ids,
                   const std::function<std::span<T>(std::size_t)>& target) const;
    Hid open_or_create_group(const std::string& group);
    Hid open_object(const std::string& path) const;
    void require_writable(const char* what) const;
    [[noreturn]] void fail(const std::string& what) const;
    /// The open file's id; a released file is opened again first (collective).
    hid_t fid() const;

    MPI_Comm comm_ = MPI_COMM_NULL;
    int rank_ = 0;
    int size_ = 1;
    std::filesystem::path final_;
    std::filesystem::path open_path_; ///< the tmp path while writing, the final path when reading
    mutable Hid file_;
    bool writable_ = false;
    bool committed_ = false;
    mutable bool released_ = false; ///< closed by release() until the next use
    bool moved_from_ = false;
    std::unique_ptr<RowScratch> scratch_;
};

} // namespace mw::output

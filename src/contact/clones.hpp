#pragma once
/// \file
/// MW_BATCH_CLONES, for the batch kernels (batch.cpp, batch_wall.cpp).
// One clone per instruction set, selected at load time (GCC function multi-versioning): the
// binary stays portable and the lanes are as wide as the machine allows. The translation unit
// is compiled with -ffp-contract=off (CMakeLists.txt), so no clone fuses a multiply-add and all
// give bitwise the scalar result.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define MW_BATCH_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define MW_BATCH_CLONES
#endif

# tests of module neighbor

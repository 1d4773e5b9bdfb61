# tests of module optimise

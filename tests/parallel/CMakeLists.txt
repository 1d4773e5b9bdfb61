# tests of module parallel

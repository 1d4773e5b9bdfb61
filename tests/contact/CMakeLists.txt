# tests of module contact

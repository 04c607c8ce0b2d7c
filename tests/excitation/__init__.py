"""Tests of the subpackage of the same name (a package, so that two folders may hold test files of one name)."""

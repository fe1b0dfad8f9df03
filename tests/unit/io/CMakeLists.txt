#SPDX - License - Identifier : BSD - 3 - Clause
pointkit_add_test(
    test_io SOURCES test_io.cpp test_io_corrupt.cpp test_io_data.cpp LIBS pointkit::io)

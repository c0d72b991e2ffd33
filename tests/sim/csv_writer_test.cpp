// SPDX-License-Identifier: MIT
// CsvWriter: one header row, fixed decimals per column (integers for counts), no trailer;
// equal values print equally (no "-0.000000"). Read back by read_csv_columns.
#include "packetgrid/sim/csv_writer.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/sim/csv_reader.hpp"
#include "test_support.hpp"

namespace packetgrid::sim {
namespace {

namespace fs = std::filesystem;

TEST(CsvWriter, WritesFixedDecimalsAndIntegersAndReadsBack) {
    const fs::path dir = testing::temp_dir("pg-csv");
    fs::create_directories(dir);
    const fs::path file = dir / "t.csv";
    {
        CsvWriter w(file, {{"t_s", 3}, {"p_mw", 6}, {"count", -1}});
        w.write_row({0.0, 1.23456789, 3.0});
        w.write_row({2.0, -1e-9, 41.6});  // -0.000000 prints as 0.000000; 41.6 rounds to 42
        w.close();
    }
    EXPECT_EQ(testing::slurp(file),
              "t_s,p_mw,count\n"
              "0.000,1.234568,3\n"
              "2.000,0.000000,42\n");
    const auto cols = read_csv_columns(file);
    EXPECT_EQ(cols.at("count"), (std::vector<double>{3.0, 42.0}));
    EXPECT_DOUBLE_EQ(cols.at("p_mw")[0], 1.234568);
    fs::remove_all(dir);
}

TEST(CsvWriter, AFolderThatIsNotThereIsAnIoError) {
    EXPECT_THROW(CsvWriter(testing::temp_dir("pg-csv-none") / "x" / "t.csv", {{"t_s", 3}}),
                 core::IoError);
}

// D6 of the security review: a diverged run once committed "nan" and exited 0.
TEST(CsvWriter, ANonFiniteValueIsRefusedNamingTheColumnAndTheRow) {
    const fs::path dir = testing::temp_dir("pg-csv-nan");
    fs::create_directories(dir);
    CsvWriter w(dir / ".timeseries.csv.tmp", {{"t_s", 3}, {"f_coi_hz", 6}, {"count", -1}});
    w.write_row({0.0, 60.0, 1.0});
    try {
        w.write_row({2.0, std::nan(""), 1.0});
        ADD_FAILURE() << "NaN was written";
    } catch (const core::SolverError& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find("timeseries.csv: f_coi_hz = nan in data row 2 (t_s = 2)"),
                  std::string::npos)
            << m;
    }
    EXPECT_THROW(w.write_row({4.0, 60.0, 1e300}), core::SolverError);  // no 64-bit integer
    fs::remove_all(dir);
}

}  // namespace
}  // namespace packetgrid::sim

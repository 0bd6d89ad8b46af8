#include "pbd/common/config.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <map>

namespace pbd::common {
namespace {

class ConfigTest : public ::testing::Test {
 protected:
  std::filesystem::path write(const std::string& text) {
    const auto p = dir_ / "pbd.yaml";
    std::ofstream(p) << text;
    return p;
  }
  EnvLookup env(std::map<std::string, std::string> vars = {}) {
    return [vars](const std::string& n) -> std::optional<std::string> {
      auto it = vars.find(n);
      if (it == vars.end()) return std::nullopt;
      return it->second;
    };
  }
  // Loads and returns the ConfigError it must throw.
  ConfigError load_error(const std::optional<std::filesystem::path>& file,
                         std::map<std::string, std::string> vars = {}) {
    try {
      (void)Config::load(file, env(std::move(vars)));
    } catch (const ConfigError& e) {
      return e;
    }
    ADD_FAILURE() << "no ConfigError";
    return ConfigError("", "", "");
  }
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("pbd-config-test-" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
            "-" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
};

TEST_F(ConfigTest, DefaultsWithoutFile) {
  const Config c = Config::load(std::nullopt, env());
  EXPECT_EQ(c.get_int("dds.domain"), 0);
  EXPECT_EQ(c.get_string("gateway.listen_address"), "127.0.0.1");
  EXPECT_EQ(c.get_int("gateway.listen_port"), 8080);
  EXPECT_DOUBLE_EQ(c.get_double("gateway.down_after_s"), 2.0);
}

TEST_F(ConfigTest, FileThenEnvironmentOverride) {
  const auto p = write("dds:\n  domain: 7\ngateway:\n  listen_port: 9000\n  down_after_s: 1.5\n");
  const Config c = Config::load(p, env({{"PBD_GATEWAY_LISTEN_PORT", "9100"}}));
  EXPECT_EQ(c.get_int("dds.domain"), 7);
  EXPECT_EQ(c.get_int("gateway.listen_port"), 9100);
  EXPECT_DOUBLE_EQ(c.get_double("gateway.down_after_s"), 1.5);
  EXPECT_NE(c.describe().find("gateway.listen_port = 9100    # PBD_GATEWAY_LISTEN_PORT"),
            std::string::npos);
  EXPECT_NE(c.describe().find("dds.domain = 7    # " + p.string()), std::string::npos);
}

TEST_F(ConfigTest, EmptyFileMeansDefaults) {
  const Config c = Config::load(write(""), env());
  EXPECT_EQ(c.get_int("gateway.listen_port"), 8080);
}

TEST_F(ConfigTest, MissingFileNamesThePath) {
  const auto e = load_error(dir_ / "nope.yaml");
  EXPECT_EQ(e.field(), "config");
  EXPECT_NE(std::string(e.what()).find("nope.yaml"), std::string::npos);
  EXPECT_NE(std::string(e.what()).find("cannot open"), std::string::npos);
}

TEST_F(ConfigTest, MalformedYamlGivesLine) {
  const auto e = load_error(write("dds:\n  domain: [1, 2\ngateway: {\n"));
  EXPECT_EQ(e.field(), "config");
  EXPECT_NE(std::string(e.what()).find("malformed YAML at line"), std::string::npos);
}

TEST_F(ConfigTest, UnknownKeyIsNamedWithItsLine) {
  const auto e = load_error(write("dds:\n  domain: 3\ngateway:\n  listen_prot: 80\n"));
  EXPECT_EQ(e.field(), "gateway.listen_prot");
  EXPECT_EQ(e.value(), "80");
  EXPECT_NE(std::string(e.what()).find("line 4"), std::string::npos);
  EXPECT_NE(std::string(e.what()).find("gateway.listen_port"), std::string::npos)
      << "lists known keys";
}

TEST_F(ConfigTest, UnknownSectionIsAnError) {
  EXPECT_EQ(load_error(write("motoin:\n  speed: 3\n")).field(), "motoin.speed");
}

TEST_F(ConfigTest, WrongTypesAndRanges) {
  EXPECT_EQ(load_error(write("gateway:\n  listen_port: eighty\n")).field(), "gateway.listen_port");
  EXPECT_EQ(load_error(write("gateway:\n  listen_port: 70000\n")).field(), "gateway.listen_port");
  EXPECT_EQ(load_error(write("gateway:\n  listen_port: 80.5\n")).field(), "gateway.listen_port");
  EXPECT_EQ(load_error(write("dds:\n  domain: 233\n")).field(), "dds.domain");
  EXPECT_EQ(load_error(write("dds:\n  domain: -1\n")).field(), "dds.domain");
  EXPECT_EQ(load_error(write("health:\n  period_s: fast\n")).field(), "health.period_s");
  EXPECT_EQ(load_error(write("log:\n  format: xml\n")).field(), "log.format");
}

TEST_F(ConfigTest, ListOrNullValueIsAnError) {
  EXPECT_EQ(load_error(write("dds:\n  domain: [1, 2]\n")).field(), "dds.domain");
  EXPECT_EQ(load_error(write("dds:\n  domain:\n")).field(), "dds.domain");
}

TEST_F(ConfigTest, TopLevelMustBeAMapping) {
  EXPECT_EQ(load_error(write("- a\n- b\n")).field(), "config");
}

TEST_F(ConfigTest, BadEnvironmentOverrideNamesTheVariable) {
  const auto e = load_error(std::nullopt, {{"PBD_DDS_DOMAIN", "300"}});
  EXPECT_EQ(e.field(), "dds.domain");
  EXPECT_EQ(e.value(), "300");
  EXPECT_NE(std::string(e.what()).find("PBD_DDS_DOMAIN"), std::string::npos);
}

TEST(ConfigKeys, EnvNamesFollowTheKeys) {
  EXPECT_EQ(env_name("gateway.listen_port"), "PBD_GATEWAY_LISTEN_PORT");
  EXPECT_EQ(env_name("dds.domain"), "PBD_DDS_DOMAIN");
}

TEST(ConfigKeys, EveryKeyIsDocumented) {
  std::ifstream in(PBD_CONFIG_DOC);
  ASSERT_TRUE(in) << PBD_CONFIG_DOC;
  const std::string doc((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // Table cells as the doc writes them: `key` and `ENV_NAME`.
  const auto cell = [](const std::string& text) {
    return std::string(1, '`').append(text).append(1, '`');
  };
  for (const auto& k : config_keys()) {
    EXPECT_NE(doc.find(cell(k.key)), std::string::npos) << k.key << " missing in docs";
    EXPECT_NE(doc.find(cell(env_name(k.key))), std::string::npos) << env_name(k.key);
  }
}

}  // namespace
}  // namespace pbd::common

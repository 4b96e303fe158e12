//! Config errors name the field by its full path and the line of its key, and a type that is
//! implemented but has no `register!` line is refused with the line to add.

use gpstps_core::config::ExperimentConfig;
use gpstps_core::{ConfigError, EnvError, EnvSpec, Environment, ExperimentError, FieldPath};
use serde::{Deserialize, Serialize};

/// A task whose impl exists but which is not registered (as if its `register!` line were
/// forgotten).
#[derive(Debug, Serialize, Deserialize)]
struct ForgottenSpec {}

#[typetag::serde(name = "forgotten")]
impl EnvSpec for ForgottenSpec {
    fn make(&self) -> Result<Box<dyn Environment>, EnvError> {
        let counter: gpstps_core::simple::CounterTask =
            serde_json::from_str(r#"{"truncate_after": 5}"#).expect("counter settings");
        counter.make()
    }
    fn describe(&self) -> String {
        "a counter under another name".into()
    }
}

fn config(env: &str, epsilon: &str) -> String {
    format!(
        "iterations = 2\nepisodes_per_iteration = 3\nseeds = 1\n\n[env]\ntype = \"{env}\"\n\n\
         [[methods]]\nname = \"random\"\naction = {{ type = \"uniform_action\" }}\n\
         duration = {{ type = \"uniform_duration\" }}\n\n[methods.learner]\ntype = \"none\"\n{epsilon}"
    )
}

fn config_error(text: &str) -> ConfigError {
    match ExperimentConfig::from_toml(text) {
        Err(ExperimentError::Config(e)) => e,
        other => panic!("expected a config error, got {other:?}"),
    }
}

#[test]
fn a_type_without_its_register_line_is_refused_with_the_line_to_add() {
    assert!(ExperimentConfig::from_toml(&config("counter", "")).is_ok());
    let e = config_error(&config("forgotten", ""));
    assert_eq!(e.path, FieldPath::dotted("env.type"));
    assert_eq!(e.line, Some(6), "{e}");
    assert!(e.message.contains("not registered"), "{e}");
    assert!(
        e.message
            .contains("gpstps::register!(Env <its type> as \"forgotten\""),
        "{e}"
    );
}

#[test]
fn errors_name_the_full_path_and_line() {
    // An unknown field below a `type` table.
    let e = config_error(&config("counter", "bogus = 1\n"));
    assert_eq!(e.path, FieldPath::dotted("methods[0].learner.bogus"), "{e}");
    assert_eq!(e.line, Some(15), "{e}");
    // A value out of range found by validation after parsing.
    let text =
        config("counter", "").replace("episodes_per_iteration = 3", "episodes_per_iteration = 0");
    let e = config_error(&text);
    assert_eq!(e.path, FieldPath::key("episodes_per_iteration"));
    assert_eq!(e.line, Some(2), "{e}");
    assert_eq!(
        e.to_string(),
        "line 2: field `episodes_per_iteration`: must be at least 1"
    );
}

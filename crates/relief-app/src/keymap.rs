//! The key map: the method keys generated from the method table, the rest from
//! `assets/keymap.toml`, and a user's file on top, checked against the actions the app knows.

use std::path::Path;

use relief_input::KeyMap;

use crate::AppError;

/// The default key map, kept as data in `assets/keymap.toml`.
pub const DEFAULT_KEYMAP: &str = include_str!("../../../assets/keymap.toml");

/// The method keys of the default key map, generated from the method table's `key` column.
pub fn method_key_defaults() -> String {
    let mut text = String::from("[bindings]\n");
    for row in relief_render::method::all_specs() {
        text.push_str(&format!(
            "\"{}{}\" = [\"{}\"]\n",
            crate::systems::actions::SHADING_PREFIX,
            row.method.id(),
            row.key
        ));
    }
    text
}

/// Builds the default key map (the method keys from the method table, the rest from
/// `assets/keymap.toml`), with `user_file`'s bindings replacing those actions' defaults.
pub fn load_keymap(user_file: Option<&Path>) -> Result<KeyMap, AppError> {
    let mut map = KeyMap::from_toml_str(&method_key_defaults(), "the method table's keys")?;
    map.merge(&KeyMap::from_toml_str(
        DEFAULT_KEYMAP,
        "assets/keymap.toml",
    )?);
    if let Some(path) = user_file {
        let user = KeyMap::load(path)?;
        let known = crate::systems::actions::known();
        // A misspelt action would otherwise bind a key to nothing, silently.
        if let Some(unknown) = user
            .actions()
            .find(|action| !known.iter().any(|k| k == action))
        {
            return Err(AppError::UnknownAction {
                path: path.to_owned(),
                action: unknown.to_owned(),
                known,
            });
        }
        map.merge(&user);
    }
    Ok(map)
}

#[cfg(test)]
mod tests {
    use crate::{AppError, load_keymap};

    #[test]
    fn every_method_has_its_table_key_in_the_default_map() {
        let map = load_keymap(None).expect("defaults");
        for row in relief_render::method::all_specs() {
            let action = format!("shading.{}", row.method.id());
            let triggers = map.triggers_for(&action);
            assert_eq!(triggers.len(), 1, "{action}");
            assert_eq!(
                triggers[0],
                relief_input::Trigger::parse(row.key).expect("a key name"),
                "{action}"
            );
        }
        assert!(
            !map.triggers_for("pause").is_empty(),
            "the file's bindings stay"
        );
    }

    #[test]
    fn a_user_key_map_overrides_defaults_and_a_misspelt_action_is_named() {
        let dir = std::env::temp_dir().join(format!("relief-keymap-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let good = dir.join("good.toml");
        std::fs::write(&good, "[bindings]\n\"pause\" = [\"P\"]\n").expect("write");
        let map = load_keymap(Some(&good)).expect("a valid user map loads");
        assert_eq!(map.triggers_for("pause").len(), 1);
        assert_eq!(
            map.triggers_for("pause")[0].to_string().to_lowercase(),
            "keyp"
        );
        assert!(
            !map.triggers_for("quit").is_empty(),
            "unlisted actions keep their defaults"
        );

        let typo = dir.join("typo.toml");
        std::fs::write(&typo, "[bindings]\n\"pasue\" = [\"P\"]\n").expect("write");
        let error = load_keymap(Some(&typo)).expect_err("a misspelt action is an error");
        assert!(matches!(error, AppError::UnknownAction { .. }));
        let message = error.to_string();
        assert!(
            message.contains("typo.toml")
                && message.contains("\"pasue\"")
                && message.contains("pause"),
            "{message}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}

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

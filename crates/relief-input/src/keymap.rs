//! Key maps: which keys and buttons trigger which named actions, loaded from TOML.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use serde::Deserialize;
use thiserror::Error;

use crate::names::Trigger;

/// Why a key map could not be loaded.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum KeyMapError {
    /// The file could not be read.
    #[error("{}: cannot read key map: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file is missing, not a regular file, or larger than its limit.
    #[error(transparent)]
    Read(#[from] relief_fs::ReadError),
    /// The text is not valid TOML or not shaped like a key map.
    #[error("{source_name}: invalid key map: {message}")]
    Parse {
        /// File name or other description of where the text came from.
        source_name: String,
        /// The TOML error, with line and column.
        message: String,
    },
    /// An action names a key or button that does not exist.
    #[error("{source_name}: action \"{action}\": unknown key \"{key}\"")]
    UnknownKey {
        /// File name or other description of where the text came from.
        source_name: String,
        /// The action whose binding is wrong.
        action: String,
        /// The name as written.
        key: String,
    },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct KeyMapFile {
    #[serde(default)]
    bindings: BTreeMap<String, Vec<String>>,
}

/// Which triggers fire which actions. Actions are plain names; what they mean is up to the app.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct KeyMap {
    // Keyed by action because that is how files are written and merged; the reverse index
    // serves event handling.
    bindings: BTreeMap<String, Vec<Trigger>>,
    by_trigger: HashMap<Trigger, Vec<String>>,
}

impl KeyMap {
    /// An empty key map.
    pub fn new() -> Self {
        Self::default()
    }

    /// Parses key map TOML; `source_name` (usually the file name) prefixes error messages.
    ///
    /// The format is a `[bindings]` table mapping each action to a list of key or button
    /// names; an empty list leaves the action unbound.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Self, KeyMapError> {
        let file: KeyMapFile = toml::from_str(text).map_err(|error| KeyMapError::Parse {
            source_name: source_name.to_owned(),
            message: error.to_string().trim_end().to_owned(),
        })?;
        // Validate every name first, then build the map and its index once: linear in the file.
        let mut map = Self::new();
        for (action, names) in file.bindings {
            let mut triggers = Vec::with_capacity(names.len());
            let mut seen = std::collections::HashSet::with_capacity(names.len());
            for name in names {
                let trigger = Trigger::parse(&name).ok_or_else(|| KeyMapError::UnknownKey {
                    source_name: source_name.to_owned(),
                    action: action.clone(),
                    key: name.clone(),
                })?;
                if seen.insert(trigger) {
                    triggers.push(trigger);
                }
            }
            map.bindings.insert(action, triggers);
        }
        map.reindex();
        Ok(map)
    }

    /// Reads and parses a key map file; errors name the file.
    pub fn load(path: &Path) -> Result<Self, KeyMapError> {
        let text = relief_fs::read_text(path, relief_fs::Limit::Config)?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// Adds a trigger to an action, keeping the action's other triggers.
    pub fn bind(&mut self, action: &str, trigger: Trigger) -> &mut Self {
        let mut triggers = self.triggers_for(action).to_vec();
        triggers.push(trigger);
        self.set(action, triggers)
    }

    /// Replaces an action's triggers; an empty list leaves the action bound to nothing.
    pub fn set(&mut self, action: &str, triggers: impl IntoIterator<Item = Trigger>) -> &mut Self {
        let mut seen = std::collections::HashSet::new();
        let unique: Vec<Trigger> = triggers.into_iter().filter(|t| seen.insert(*t)).collect();
        self.bindings.insert(action.to_owned(), unique);
        self.reindex();
        self
    }

    /// Overlays `other`: every action it mentions takes `other`'s triggers; the rest keep
    /// theirs. This is how a user file overrides the defaults.
    pub fn merge(&mut self, other: &KeyMap) -> &mut Self {
        for (action, triggers) in &other.bindings {
            self.bindings.insert(action.clone(), triggers.clone());
        }
        self.reindex();
        self
    }

    /// The actions a trigger fires, in action-name order.
    pub fn actions_for(&self, trigger: Trigger) -> &[String] {
        self.by_trigger.get(&trigger).map_or(&[], Vec::as_slice)
    }

    /// The triggers of an action.
    pub fn triggers_for(&self, action: &str) -> &[Trigger] {
        self.bindings.get(action).map_or(&[], Vec::as_slice)
    }

    /// All actions the map mentions, bound or not, in name order.
    pub fn actions(&self) -> impl Iterator<Item = &str> {
        self.bindings.keys().map(String::as_str)
    }

    fn reindex(&mut self) {
        self.by_trigger.clear();
        for (action, triggers) in &self.bindings {
            for trigger in triggers {
                self.by_trigger
                    .entry(*trigger)
                    .or_default()
                    .push(action.clone());
            }
        }
    }
}

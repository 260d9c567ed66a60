//! What a validated run asks of VK_LAYER_KHRONOS_validation: the core checks,
//! synchronization validation (hazard tracking) and best practices, and the one
//! list of messages that are let through, each with the reason it cannot be fixed.

use ash::vk;

/// The layer features every validated instance turns on (through
/// `VkValidationFeaturesEXT`; the layer-settings extension is newer than the
/// layer Debian 12 ships, 1.3.239).
pub const ENABLED_FEATURES: [vk::ValidationFeatureEnableEXT; 2] = [
    vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION,
    vk::ValidationFeatureEnableEXT::BEST_PRACTICES,
];

/// A message the layer may report without failing the run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Allowed {
    /// The message's ID name (`pMessageIdName`), matched exactly.
    pub id: &'static str,
    /// Also required in the message text (empty: any text with that ID).
    pub contains: &'static str,
    /// Why it cannot be fixed in cubeflect.
    pub reason: &'static str,
}

/// Every message let through. Anything else the layer says fails the run.
pub const ALLOWED: &[Allowed] = &[
    Allowed {
        id: "UNASSIGNED-BestPractices-vkCreateInstance-specialuse-extension-debugging",
        contains: "VK_EXT_validation_features",
        reason: "best practices flags the extension that turns best practices and hazard tracking on (layer 1.3.239 has no VK_EXT_layer_settings to ask for them another way)",
    },
    Allowed {
        id: "UNASSIGNED-BestPractices-vkCreateInstance-specialuse-extension-debugging",
        contains: "VK_EXT_debug_utils",
        reason: "validation needs VK_EXT_debug_utils: its messenger reports every other message, and the object names make them readable",
    },
];

/// The entry of `ALLOWED` that lets this message through, if any.
pub fn allowed(id: &str, text: &str) -> Option<&'static Allowed> {
    ALLOWED.iter().find(|a| a.id == id && text.contains(a.contains))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_named_message_with_its_text_is_let_through() {
        let id = ALLOWED[0].id;
        assert!(allowed(
            id,
            "vkCreateInstance(): Attempting to enable extension VK_EXT_debug_utils"
        )
        .is_some());
        // The same ID about another extension is a finding, not the known one.
        assert!(allowed(id, "Attempting to enable extension VK_EXT_tooling_info").is_none());
        assert!(allowed("SYNC-HAZARD-READ-AFTER-WRITE", "VK_EXT_debug_utils").is_none());
        assert!(allowed("", "").is_none());
    }

    #[test]
    fn the_readme_lists_every_allowed_message() {
        let readme = include_str!("../../README.md");
        for a in ALLOWED {
            let row = format!("| `{}` | `{}` | {} |", a.id, a.contains, a.reason);
            assert!(readme.contains(&row), "README.md's Validation table lacks\n{row}");
        }
    }

    #[test]
    fn every_allowed_message_says_why() {
        for a in ALLOWED {
            assert!(!a.id.is_empty() && a.reason.len() > 20, "{a:?}");
            assert!(!a.id.starts_with("SYNC-"), "hazards are fixed, never allowed: {a:?}");
        }
    }
}

//! The list of prompts: file, required and optional placeholders, and the shipped text.

/// One prompt template.
#[derive(Debug)]
pub struct TemplateSpec {
    /// `<agent>/<name>`, the file `prompts/<agent>/<name>.txt`.
    pub name: &'static str,
    pub required: &'static [&'static str],
    pub optional: &'static [&'static str],
    pub text: &'static str,
}

impl TemplateSpec {
    pub fn file(&self) -> String {
        format!("prompts/{}.txt", self.name)
    }
}

macro_rules! template {
    ($name:literal, [$($r:literal),*], [$($o:literal),*]) => {
        TemplateSpec {
            name: $name,
            required: &[$($r),*],
            optional: &[$($o),*],
            text: include_str!(concat!("../../prompts/", $name, ".txt")),
        }
    };
}

/// Every prompt the agents use.
pub static BUILTIN: &[TemplateSpec] = &[
    template!(
        "infoseeker/seek_first",
        ["domain", "goal", "observation"],
        []
    ),
    template!(
        "infoseeker/seek_again",
        ["domain", "goal", "history"],
        ["observation", "uncertainty"]
    ),
    template!("infoseeker/extract", ["domain", "goal", "history"], []),
    template!(
        "infoseeker/plan",
        ["domain", "goal", "history", "insights"],
        ["observation"]
    ),
    template!(
        "react/prompt",
        ["examples", "goal", "observation", "transcript"],
        ["domain", "uncertainty"]
    ),
    template!(
        "react/prompt_bridge",
        ["examples", "goal", "observation", "transcript"],
        ["domain", "uncertainty"]
    ),
    template!("react/example_arm", [], []),
    template!("react/example_nav", [], []),
    template!("react/example_paint", [], []),
    template!("react/example_stack", [], []),
    template!(
        "adaplanner/solution",
        ["api", "example", "goal", "state"],
        ["domain", "uncertainty"]
    ),
    template!(
        "adaplanner/fix",
        ["api", "example", "goal", "state", "error"],
        ["domain", "uncertainty", "code"]
    ),
    template!("adaplanner/check", ["code"], []),
    template!("adaplanner/start_from", ["previous", "revised"], []),
    template!("adaplanner/api_arm", [], []),
    template!("adaplanner/api_nav", [], []),
    template!("adaplanner/api_paint", [], []),
    template!("adaplanner/api_stack", [], []),
    template!("adaplanner/api_bridge", [], []),
    template!("adaplanner/example_arm", [], []),
    template!("adaplanner/example_nav", [], []),
    template!("adaplanner/example_paint", [], []),
    template!("adaplanner/example_stack", [], []),
    template!(
        "llm3/backtrack",
        ["domain", "goal", "state", "traces"],
        ["uncertainty"]
    ),
    template!(
        "llm3/scratch",
        ["domain", "goal", "state", "traces"],
        ["uncertainty"]
    ),
    template!(
        "vanilla/plan",
        ["domain", "goal", "state", "history"],
        ["uncertainty"]
    ),
    template!(
        "icl/plan",
        ["domain", "goal", "state", "history", "demonstrations"],
        ["uncertainty"]
    ),
    template!("icl/demos_arm", [], []),
    template!("icl/demos_nav", [], []),
    template!("icl/demos_paint", [], []),
    template!("icl/demos_stack", [], []),
    template!("common/uncertainty", [], []),
];

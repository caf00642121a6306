//! What a test needs from the machine (tmux, the model file): under `CI=true` a missing
//! prerequisite fails the test; elsewhere the test is skipped with a line saying why.

/// Whether the test can go on. `missing` is `None` when the prerequisite is there, else why it
/// is not and how to get it. Under `CI=true`, where `.ci/run` installs every prerequisite, a
/// missing one panics: a skip there would turn a broken machine into a green run.
pub fn available(missing: Option<String>) -> bool {
    let Some(why) = missing else {
        return true;
    };
    // libtest runs each test on a thread named after it.
    let test = std::thread::current()
        .name()
        .unwrap_or("this test")
        .to_string();
    if std::env::var("CI").is_ok_and(|v| v.eq_ignore_ascii_case("true") || v == "1") {
        panic!("{test}: {why} (CI=true: a missing prerequisite fails the test)");
    }
    eprintln!("SKIPPED {test}: {why}");
    false
}

// Browser tests of issue 28 (the tablet UI tells the truth about the robot; the blocked
// workflows; words and layout), on one ankled and one browser (harness.mjs), run by ctest as
// web.clinic: the truth about the robot (truth_tests.mjs), the limits and their history
// (limits_tests.mjs, with the stiff simulated patient from there on), the workflows
// (workflow_tests.mjs), the accounts an admin manages (accounts_tests.mjs), clinical words
// (words_tests.mjs), the layout and the progress chart (layout_tests.mjs), issue 29's patients
// from other robots (clinic_patients_tests.mjs). Each test was seen
// failing on the code before its fix. Ends with "N passed, N failed"; UI_TEST_ONLY=REGEX runs some.
import { runAll } from "./harness.mjs";
import { limitsTests } from "./limits_tests.mjs";
import { truthTests } from "./truth_tests.mjs";
import { workflowTests } from "./workflow_tests.mjs";
import { accountsTests } from "./accounts_tests.mjs";
import { wordsTests } from "./words_tests.mjs";
import { layoutTests } from "./layout_tests.mjs";
import { clinicPatientsTests } from "./clinic_patients_tests.mjs";

truthTests();
limitsTests();
workflowTests();
accountsTests();
wordsTests();
layoutTests();
clinicPatientsTests();
await runAll();
